//! Which BVH joint plays which body role, from the names real files use (CMU MotionBuilder
//! and 3ds Max, Biovision, Second Life / Poser, Mixamo, MakeHuman, Unreal), with the hips
//! found from the tree (the common ancestor of both legs and the head).

use std::collections::BTreeMap;
use std::path::Path;

use serde::Serialize;

use crate::body::joint::BodyJoint;
use crate::bvh::{Bvh, JointId};
use crate::error::{Error, Mismatch, Result};

mod topology;

use topology::by_topology;

/// A body role a BVH joint can play. Sided roles come in left and right.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "camelCase")]
pub enum Role {
    /// The pelvis: the root of legs and spine.
    Hips,
    /// The base of the neck.
    Neck,
    /// The head.
    Head,
    /// Clavicle base.
    LeftShoulder,
    /// Shoulder joint.
    LeftUpperArm,
    /// Elbow.
    LeftLowerArm,
    /// Wrist.
    LeftHand,
    /// Hip joint.
    LeftUpperLeg,
    /// Knee.
    LeftLowerLeg,
    /// Ankle.
    LeftFoot,
    /// Ball of the foot.
    LeftToes,
    /// Clavicle base.
    RightShoulder,
    /// Shoulder joint.
    RightUpperArm,
    /// Elbow.
    RightLowerArm,
    /// Wrist.
    RightHand,
    /// Hip joint.
    RightUpperLeg,
    /// Knee.
    RightLowerLeg,
    /// Ankle.
    RightFoot,
    /// Ball of the foot.
    RightToes,
}

impl Role {
    /// True for the body's left side.
    pub fn is_left(self) -> bool {
        self.body_joint().name().starts_with("left")
    }

    /// True for the body's right side.
    pub fn is_right(self) -> bool {
        self.body_joint().name().starts_with("right")
    }

    /// The body joint this role coincides with.
    pub fn body_joint(self) -> BodyJoint {
        match self {
            Role::Hips => BodyJoint::Hips,
            Role::Neck => BodyJoint::Neck,
            Role::Head => BodyJoint::Head,
            Role::LeftShoulder => BodyJoint::LeftShoulder,
            Role::LeftUpperArm => BodyJoint::LeftUpperArm,
            Role::LeftLowerArm => BodyJoint::LeftLowerArm,
            Role::LeftHand => BodyJoint::LeftHand,
            Role::LeftUpperLeg => BodyJoint::LeftUpperLeg,
            Role::LeftLowerLeg => BodyJoint::LeftLowerLeg,
            Role::LeftFoot => BodyJoint::LeftFoot,
            Role::LeftToes => BodyJoint::LeftToes,
            Role::RightShoulder => BodyJoint::RightShoulder,
            Role::RightUpperArm => BodyJoint::RightUpperArm,
            Role::RightLowerArm => BodyJoint::RightLowerArm,
            Role::RightHand => BodyJoint::RightHand,
            Role::RightUpperLeg => BodyJoint::RightUpperLeg,
            Role::RightLowerLeg => BodyJoint::RightLowerLeg,
            Role::RightFoot => BodyJoint::RightFoot,
            Role::RightToes => BodyJoint::RightToes,
        }
    }

    /// The role that coincides with `joint`, if any.
    pub fn for_body_joint(joint: BodyJoint) -> Option<Role> {
        ALL_ROLES.into_iter().find(|r| r.body_joint() == joint)
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Side {
    Left,
    Right,
}

/// Splits a joint name into its side and a lower-case base without punctuation:
/// `mixamorig:LeftUpLeg` is (left, `upleg`), `upperleg01.L` (left, `upperleg01`),
/// `lShldr` (left, `shldr`), `thigh_l` (left, `thigh`).
fn split_side(name: &str) -> (Option<Side>, String) {
    let name = name.rsplit(':').next().unwrap_or(name);
    let lower = name.to_ascii_lowercase();
    let clean = |s: &str| s.chars().filter(char::is_ascii_alphanumeric).collect::<String>().to_ascii_lowercase();
    for (prefix, side) in [("left", Side::Left), ("right", Side::Right)] {
        if let Some(rest) = lower.strip_prefix(prefix) {
            return (Some(side), clean(rest));
        }
    }
    let trimmed = lower.trim_start_matches('_');
    for (suffix, side) in [("l", Side::Left), ("r", Side::Right)] {
        for sep in ['_', '.', '-', ' '] {
            if let Some(rest) = trimmed.strip_suffix(&format!("{sep}{suffix}")) {
                return (Some(side), clean(rest));
            }
        }
    }
    // `lShldr`, `LHipJoint`, `rForeArm`: a side letter before a capital.
    let base = name.trim_start_matches('_');
    let mut chars = base.chars();
    if let (Some(first), Some(second)) = (chars.next(), chars.next()) {
        let side = match first {
            'l' | 'L' => Some(Side::Left),
            'r' | 'R' => Some(Side::Right),
            _ => None,
        };
        if side.is_some() && second.is_ascii_uppercase() {
            return (side, clean(&base[1..]));
        }
        // CMU's `lhand`, `rhand`.
        if side.is_some() && ["hand", "fingers", "thumb"].contains(&clean(&base[1..]).as_str()) {
            return (side, clean(&base[1..]));
        }
    }
    (None, clean(name))
}

/// Base names per sided role, most specific first.
const SIDED: [(&[&str], Role, Role); 8] = [
    (&["upperarm", "upperarm01", "uparm", "arm", "shldr"], Role::LeftUpperArm, Role::RightUpperArm),
    (&["forearm", "lowerarm", "lowerarm01", "elbow", "lowarm", "loarm"], Role::LeftLowerArm, Role::RightLowerArm),
    (&["wrist", "hand"], Role::LeftHand, Role::RightHand),
    (&["upleg", "upperleg", "upperleg01", "thigh", "hip"], Role::LeftUpperLeg, Role::RightUpperLeg),
    (
        &["leg", "lowerleg", "lowerleg01", "knee", "shin", "calf", "lowleg", "loleg"],
        Role::LeftLowerLeg,
        Role::RightLowerLeg,
    ),
    (&["foot", "ankle"], Role::LeftFoot, Role::RightFoot),
    (&["toebase", "toe", "toes", "ball"], Role::LeftToes, Role::RightToes),
    (&["collar", "clavicle", "shoulder"], Role::LeftShoulder, Role::RightShoulder),
];

/// The joint of each role found, and what could not be found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Mapping {
    /// Role to BVH joint.
    pub roles: BTreeMap<Role, JointId>,
}

impl Mapping {
    /// The joint playing `role`.
    pub fn get(&self, role: Role) -> Option<JointId> {
        self.roles.get(&role).copied()
    }

    /// The role a joint plays, if any.
    pub fn role_of(&self, joint: JointId) -> Option<Role> {
        self.roles.iter().find(|(_, j)| **j == joint).map(|(r, _)| *r)
    }
}

/// Every role.
pub const ALL_ROLES: [Role; 19] = [
    Role::Hips,
    Role::Neck,
    Role::Head,
    Role::LeftShoulder,
    Role::LeftUpperArm,
    Role::LeftLowerArm,
    Role::LeftHand,
    Role::LeftUpperLeg,
    Role::LeftLowerLeg,
    Role::LeftFoot,
    Role::LeftToes,
    Role::RightShoulder,
    Role::RightUpperArm,
    Role::RightLowerArm,
    Role::RightHand,
    Role::RightUpperLeg,
    Role::RightLowerLeg,
    Role::RightFoot,
    Role::RightToes,
];

/// Roles every humanoid must have: all but the neck, the clavicles and the toes.
fn required() -> impl Iterator<Item = Role> {
    ALL_ROLES.into_iter().filter(|r| {
        !matches!(r, Role::Neck | Role::LeftShoulder | Role::RightShoulder | Role::LeftToes | Role::RightToes)
    })
}

/// True when `a` is `b` or an ancestor of it.
pub fn is_ancestor(bvh: &Bvh, a: JointId, mut b: JointId) -> bool {
    loop {
        if a == b {
            return true;
        }
        match bvh.joint(b).parent {
            Some(p) => b = p,
            None => return false,
        }
    }
}

/// Maps a BVH's joints onto body roles by name. `overrides` (role to joint name, from
/// `--map`) win.
///
/// # Errors
/// A [`Mismatch`] naming a map entry the BVH lacks, or the roles that could not be found.
pub fn map(bvh: &Bvh, overrides: &BTreeMap<Role, String>) -> Result<Mapping, Mismatch> {
    let names: Vec<(Option<Side>, String)> = bvh.joints.iter().map(|j| split_side(&j.name)).collect();
    let mut roles: BTreeMap<Role, JointId> = BTreeMap::new();
    let has = |base: &str, side: Side| names.iter().any(|(s, b)| *s == Some(side) && b == base);
    for side in [Side::Left, Side::Right] {
        // With a collar, "shoulder" is the upper arm (3ds Max, Biovision); without, it is
        // the clavicle (MotionBuilder, Mixamo).
        let collar = has("collar", side) || has("clavicle", side);
        for (aliases, left, right) in SIDED {
            let role = if side == Side::Left { left } else { right };
            let mut aliases: Vec<&str> = aliases.to_vec();
            if collar && role_is_upper_arm(role) {
                aliases.push("shoulder");
            }
            if collar && role_is_shoulder(role) {
                aliases.retain(|a| *a != "shoulder");
            }
            // A base that also names a joint further down the same chain is the deeper one
            // (MakeHuman's `__UpLeg_L` stub above `UpLeg_L`).
            let found = aliases.iter().find_map(|alias| {
                names.iter().enumerate().rev().find(|(_, (s, b))| *s == Some(side) && b == alias).map(|(i, _)| i)
            });
            if let Some(i) = found {
                roles.insert(role, JointId(i as u16));
            }
        }
    }
    let unsided =
        |aliases: &[&str]| aliases.iter().find_map(|alias| names.iter().position(|(s, b)| s.is_none() && b == alias));
    if let Some(i) = unsided(&["head"]) {
        roles.insert(Role::Head, JointId(i as u16));
    }
    if let Some(i) = unsided(&["lowerneck", "neck", "neck01", "neck1"]) {
        roles.insert(Role::Neck, JointId(i as u16));
    }
    for (role, name) in overrides {
        let id = bvh.find(name).ok_or_else(|| {
            Mismatch::new(format!("a BVH joint named {name:?} for {}, as the map says", role.body_joint()), "none")
        })?;
        roles.insert(*role, id);
    }
    // The hips: the deepest joint above both legs and the head.
    if !overrides.contains_key(&Role::Hips) {
        if let (Some(l), Some(r), Some(h)) =
            (roles.get(&Role::LeftUpperLeg), roles.get(&Role::RightUpperLeg), roles.get(&Role::Head))
        {
            let hips = (0..bvh.joints.len())
                .rev()
                .map(|i| JointId(i as u16))
                .find(|&a| is_ancestor(bvh, a, *l) && is_ancestor(bvh, a, *r) && is_ancestor(bvh, a, *h));
            if let Some(hips) = hips {
                roles.insert(Role::Hips, hips);
            }
        }
    }
    if required().any(|r| !roles.contains_key(&r)) {
        for (role, joint) in by_topology(bvh) {
            roles.entry(role).or_insert(joint);
        }
    }
    let missing: Vec<&'static str> =
        required().filter(|r| !roles.contains_key(r)).map(|r| r.body_joint().name()).collect();
    if !missing.is_empty() {
        return Err(Mismatch::new(
            "a humanoid skeleton",
            format!("no joint for {} (name them with --map)", missing.join(", ")),
        ));
    }
    Ok(Mapping { roles })
}

fn role_is_upper_arm(r: Role) -> bool {
    matches!(r, Role::LeftUpperArm | Role::RightUpperArm)
}

fn role_is_shoulder(r: Role) -> bool {
    matches!(r, Role::LeftShoulder | Role::RightShoulder)
}

/// Reads a `--map` file: TOML with one key per role, named as `measure` names the joints,
/// and the BVH joint that plays it: `leftUpperArm = "LeftArm"`.
///
/// # Errors
/// [`Error::Io`] when the file cannot be read, [`Error::Fit`] naming the file for bad TOML
/// or a key that is not a role.
pub fn read_map(path: &Path) -> Result<BTreeMap<Role, String>> {
    let text = std::fs::read_to_string(path).map_err(|source| Error::Io { path: path.into(), source })?;
    let fit_error = |problem: Mismatch| Error::Fit { path: path.into(), problem };
    let table: BTreeMap<String, String> = toml::from_str(&text)
        .map_err(|e| fit_error(Mismatch::new("role = \"joint\" lines", e.message().to_owned())))?;
    table
        .into_iter()
        .map(|(key, joint)| {
            BodyJoint::from_name(&key)
                .and_then(Role::for_body_joint)
                .map(|r| (r, joint))
                .ok_or_else(|| fit_error(Mismatch::new("a role such as leftUpperArm", format!("{key:?}"))))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bvh::parse_str;

    /// With every name replaced by a number, the tree's shape finds the same joints as the
    /// CMU names do.
    #[test]
    fn topology_finds_what_names_find() {
        let text = crate::synth::dance::sample();
        let by_name = map(&parse_str(&text).unwrap(), &BTreeMap::new()).unwrap();
        let mut anonymous = String::new();
        let mut k = 0;
        for line in text.lines() {
            let t = line.trim_start();
            if t.starts_with("JOINT ") || t.starts_with("ROOT ") {
                let keyword = t.split_whitespace().next().unwrap();
                anonymous.push_str(&format!("{}{keyword} J{k}\n", &line[..line.len() - t.len()]));
                k += 1;
            } else {
                anonymous.push_str(line);
                anonymous.push('\n');
            }
        }
        let bvh = parse_str(&anonymous).unwrap();
        let by_shape = map(&bvh, &BTreeMap::new()).unwrap();
        for (role, joint) in &by_name.roles {
            assert_eq!(by_shape.get(*role), Some(*joint), "{role:?}");
        }
    }

    /// The dance's CMU names rewritten in other conventions map onto the same joints.
    #[test]
    // Long: a table of real naming conventions, one block each.
    fn every_convention_maps_onto_the_same_joints() {
        let text = crate::synth::dance::sample();
        let cmu = map(&parse_str(&text).unwrap(), &BTreeMap::new()).unwrap();
        let conventions: [(&str, &[(&str, &str)]); 4] = [
            (
                "Mixamo",
                &[
                    ("Hips", "mixamorig:Hips"),
                    ("LeftUpLeg", "mixamorig:LeftUpLeg"),
                    ("LeftLeg", "mixamorig:LeftLeg"),
                    ("LeftFoot", "mixamorig:LeftFoot"),
                    ("RightUpLeg", "mixamorig:RightUpLeg"),
                    ("RightLeg", "mixamorig:RightLeg"),
                    ("RightFoot", "mixamorig:RightFoot"),
                    ("Spine", "mixamorig:Spine"),
                    ("Neck", "mixamorig:Neck"),
                    ("Head", "mixamorig:Head"),
                    ("LeftShoulder", "mixamorig:LeftShoulder"),
                    ("LeftArm", "mixamorig:LeftArm"),
                    ("LeftForeArm", "mixamorig:LeftForeArm"),
                    ("LeftHand", "mixamorig:LeftHand"),
                    ("RightShoulder", "mixamorig:RightShoulder"),
                    ("RightArm", "mixamorig:RightArm"),
                    ("RightForeArm", "mixamorig:RightForeArm"),
                    ("RightHand", "mixamorig:RightHand"),
                ],
            ),
            (
                "Second Life",
                &[
                    ("Hips", "hip"),
                    ("LeftUpLeg", "lThigh"),
                    ("LeftLeg", "lShin"),
                    ("LeftFoot", "lFoot"),
                    ("RightUpLeg", "rThigh"),
                    ("RightLeg", "rShin"),
                    ("RightFoot", "rFoot"),
                    ("Spine", "abdomen"),
                    ("Spine1", "chest"),
                    ("Neck", "neck"),
                    ("Head", "head"),
                    ("LeftShoulder", "lCollar"),
                    ("LeftArm", "lShldr"),
                    ("LeftForeArm", "lForeArm"),
                    ("LeftHand", "lHand"),
                    ("RightShoulder", "rCollar"),
                    ("RightArm", "rShldr"),
                    ("RightForeArm", "rForeArm"),
                    ("RightHand", "rHand"),
                ],
            ),
            (
                "Unreal",
                &[
                    ("Hips", "pelvis"),
                    ("LeftUpLeg", "thigh_l"),
                    ("LeftLeg", "calf_l"),
                    ("LeftFoot", "foot_l"),
                    ("LeftToeBase", "ball_l"),
                    ("RightUpLeg", "thigh_r"),
                    ("RightLeg", "calf_r"),
                    ("RightFoot", "foot_r"),
                    ("RightToeBase", "ball_r"),
                    ("Spine", "spine_01"),
                    ("Neck", "neck_01"),
                    ("Head", "head"),
                    ("LeftShoulder", "clavicle_l"),
                    ("LeftArm", "upperarm_l"),
                    ("LeftForeArm", "lowerarm_l"),
                    ("LeftHand", "hand_l"),
                    ("RightShoulder", "clavicle_r"),
                    ("RightArm", "upperarm_r"),
                    ("RightForeArm", "lowerarm_r"),
                    ("RightHand", "hand_r"),
                ],
            ),
            (
                "MakeHuman",
                &[
                    ("LeftUpLeg", "upperleg01.L"),
                    ("LeftLeg", "lowerleg01.L"),
                    ("LeftFoot", "foot.L"),
                    ("RightUpLeg", "upperleg01.R"),
                    ("RightLeg", "lowerleg01.R"),
                    ("RightFoot", "foot.R"),
                    ("Neck", "neck01"),
                    ("Head", "head"),
                    ("LeftShoulder", "clavicle.L"),
                    ("LeftArm", "upperarm01.L"),
                    ("LeftForeArm", "lowerarm01.L"),
                    ("LeftHand", "wrist.L"),
                    ("RightShoulder", "clavicle.R"),
                    ("RightArm", "upperarm01.R"),
                    ("RightForeArm", "lowerarm01.R"),
                    ("RightHand", "wrist.R"),
                ],
            ),
        ];
        for (convention, names) in conventions {
            let mut renamed = String::new();
            for line in text.lines() {
                let t = line.trim_start();
                let keyword = t.split_whitespace().next().unwrap_or("");
                let name = t.split_whitespace().nth(1).unwrap_or("");
                match names.iter().find(|(cmu, _)| *cmu == name) {
                    Some((_, new)) if keyword == "JOINT" || keyword == "ROOT" => {
                        renamed.push_str(&format!("{}{keyword} {new}\n", &line[..line.len() - t.len()]));
                    }
                    _ => {
                        renamed.push_str(line);
                        renamed.push('\n');
                    }
                }
            }
            let bvh = parse_str(&renamed).unwrap();
            let mapping = map(&bvh, &BTreeMap::new()).unwrap_or_else(|e| panic!("{convention}: {e}"));
            for role in required() {
                assert_eq!(mapping.get(role), cmu.get(role), "{convention}: {role:?}");
            }
        }
    }

    #[test]
    fn sides_and_bases_of_every_convention() {
        let cases = [
            ("LeftUpLeg", Some(Side::Left), "upleg"),
            ("mixamorig1:RightForeArm", Some(Side::Right), "forearm"),
            ("upperleg01.L", Some(Side::Left), "upperleg01"),
            ("lShldr", Some(Side::Left), "shldr"),
            ("thigh_r", Some(Side::Right), "thigh"),
            ("LHipJoint", Some(Side::Left), "hipjoint"),
            ("lhand", Some(Side::Left), "hand"),
            ("lowerback", None, "lowerback"),
            ("__UpLeg_L", Some(Side::Left), "upleg"),
            ("spine_01", None, "spine01"),
            ("Hips", None, "hips"),
        ];
        for (name, side, base) in cases {
            assert_eq!(split_side(name), (side, base.to_owned()), "{name}");
        }
    }
}
