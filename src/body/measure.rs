//! The body skeleton by measurement (DESIGN §2, the paper's §1.2).
//!
//! Takes the body in scene space (metres, +Y up, facing +Z, feet on y = 0). Slices it into
//! horizontal contours, finds the landmarks where contours split and where girth is
//! smallest (crotch, armpits, neck), segments the skin into head, torso, arms and legs, and
//! places each joint at the centre of a contour at its anthropometric position: horizontal
//! slices for the trunk and legs, slices across the limb's own axis for the arms.

use std::collections::BTreeMap;

use glam::{Vec2, Vec3};
use serde::Serialize;

use super::joint::{BodyJoint, Side, Skeleton};
use super::slice::{self, Contour, Plane, Section};
use crate::error::Mismatch;

/// The most horizontal slices through the body: about 4 mm apart on an adult.
const MAX_SLICES: usize = 400;
/// The fewest, for the coarsest meshes.
const MIN_SLICES: usize = 160;

/// Anthropometric positions as fractions of stature (after Drillis and Contini's segment
/// proportions, checked against the corpus's rigged bodies).
mod fraction {
    /// Hip joint centre height, as a fraction of the crotch height. A human's hip joint lies
    /// about a tenth of the crotch height above the crotch (MakeHuman's CMU rig: 1.12);
    /// stylised figures put it at the top of the leg (the Khronos rigged figure: 0.96). This
    /// value sits between, within 4% of stature of both references.
    pub const HIP: f32 = 1.04;
    /// Knee joint centre height, as a fraction of the crotch height (which follows the legs'
    /// own length, so long or short legs are measured alike).
    pub const KNEE: f32 = 0.565;
    /// Ankle joint centre height.
    pub const ANKLE: f32 = 0.050;
    /// Shin height where the two legs are first told apart.
    pub const SHIN: f32 = 0.12;
    /// Shoulder (glenohumeral) joint centre height.
    pub const SHOULDER: f32 = 0.815;
    /// How far in from the torso's side at the armpit the shoulder joint lies.
    pub const SHOULDER_INSET: f32 = 0.010;
    /// Elbow, as a fraction of the shoulder-to-fingertip distance.
    pub const ELBOW: f32 = 0.40;
    /// Wrist, as a fraction of the shoulder-to-fingertip distance.
    pub const WRIST: f32 = 0.745;
    /// Ball of the foot, as a fraction of heel-to-toe length.
    pub const BALL: f32 = 0.74;
}

/// The body's parts, as the skin is segmented.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "camelCase")]
pub enum Part {
    /// Above the neck.
    Head,
    /// Between the crotch, the armpits and the neck.
    Torso,
    /// The body's left arm (+x).
    LeftArm,
    /// The body's right arm (-x).
    RightArm,
    /// The body's left leg (+x).
    LeftLeg,
    /// The body's right leg (-x).
    RightLeg,
}

/// The pose the arms were found in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Pose {
    /// Arms within 25 degrees of horizontal.
    #[serde(rename = "T")]
    T,
    /// Arms 25 to 65 degrees below horizontal.
    #[serde(rename = "A")]
    A,
    /// Arms more than 65 degrees below horizontal.
    #[serde(rename = "arms-down")]
    ArmsDown,
}

/// Heights of the landmarks, metres above the floor.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Landmarks {
    /// Where the two leg contours become one torso contour.
    pub crotch_m: f32,
    /// Where the arms leave the torso.
    pub armpit_m: f32,
    /// The narrowest section between the shoulders and the head.
    pub neck_m: f32,
}

/// Body measurements an apparel user expects, metres.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Measurements {
    /// Floor to the top of the head.
    pub stature_m: f32,
    /// Between the outer edges of the shoulder joints (joint distance plus one upper-arm
    /// thickness).
    pub shoulder_width_m: f32,
    /// Torso girth just below the armpits.
    pub chest_girth_m: f32,
    /// Smallest torso girth between hips and chest.
    pub waist_girth_m: f32,
    /// Largest torso girth between the crotch and the waist.
    pub hip_girth_m: f32,
    /// Crotch height.
    pub inseam_m: f32,
    /// Shoulder joint to wrist, through the elbow (mean of both arms).
    pub arm_length_m: f32,
    /// Hip joint to ankle, through the knee (mean of both legs).
    pub leg_length_m: f32,
    /// Every bone: `"parent-child"` to length.
    pub segments_m: BTreeMap<String, f32>,
}

/// What measurement finds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Measured {
    /// The arms' pose.
    pub pose: Pose,
    /// Landmark heights.
    pub landmarks: Landmarks,
    /// The measurements.
    pub measurements: Measurements,
    /// The joints, scene space.
    #[serde(skip)]
    pub skeleton: Skeleton,
    /// Per vertex of the mesh, its part (`None` for vertices not in the body).
    #[serde(skip)]
    pub parts: Vec<Option<Part>>,
}

/// The slices and what was found in them.
struct Slices {
    dy: f32,
    sections: Vec<Section>,
}

impl Slices {
    fn index(&self, y: f32) -> usize {
        ((y / self.dy - 0.5).round().max(0.0) as usize).min(self.sections.len() - 1)
    }
    fn y(&self, k: usize) -> f32 {
        (k as f32 + 0.5) * self.dy
    }
}

/// The index of the contour that spans `x` (the first, i.e. largest, of several), else of
/// the one whose centre is nearest.
fn spanning(contours: &[Contour], x: f32) -> Option<usize> {
    contours.iter().position(|c| c.spans(x, 0.0)).or_else(|| {
        contours
            .iter()
            .enumerate()
            .min_by(|a, b| (a.1.centre().x - x).abs().total_cmp(&(b.1.centre().x - x).abs()))
            .map(|(i, _)| i)
    })
}

fn to_3d(c: &Contour, y: f32) -> Vec3 {
    let m = c.centre();
    Vec3::new(m.x, y, m.y)
}

/// What the slicing found, shared by the steps that place the joints.
struct Found<'a> {
    positions: &'a [Vec3],
    weld: &'a [u32],
    triangles: &'a [[u32; 3]],
    height: f32,
    slices: Slices,
    legs: Legs,
    /// Per slice, the index of the torso's contour (the one spanning x = 0) in its section.
    central_k: Vec<Option<usize>>,
    crotch_y: f32,
    armpit_y: f32,
    neck_y: f32,
    torso_at_armpit: Contour,
    parts: Vec<Option<Part>>,
}

impl Found<'_> {
    /// Per slice, the torso's contour.
    fn central(&self) -> Vec<Option<&Contour>> {
        central(&self.slices, &self.central_k)
    }

    /// The centre of the torso's contour at height `y`.
    fn centre_at(&self, y: f32) -> Option<Vec3> {
        let k = self.slices.index(y);
        central_k_at(&self.slices, &self.central_k, k).map(|c| to_3d(c, y))
    }
}

fn central_k_at<'s>(slices: &'s Slices, central_k: &[Option<usize>], k: usize) -> Option<&'s Contour> {
    central_k.get(k).copied().flatten().and_then(|i| slices.sections.get(k)?.contours.get(i))
}

fn central<'s>(slices: &'s Slices, central_k: &[Option<usize>]) -> Vec<Option<&'s Contour>> {
    (0..slices.sections.len()).map(|k| central_k_at(slices, central_k, k)).collect()
}

/// `expected` was looked for, and nothing was found.
fn none_found(expected: &'static str) -> Mismatch {
    Mismatch::new(expected, "none")
}

/// Measures a body. `positions` are in scene space; `triangles` are the body's only;
/// `weld` maps each vertex to its welded representative.
///
/// # Errors
/// A [`Mismatch`] naming what was looked for and not found.
pub fn measure(positions: &[Vec3], weld: &[u32], triangles: &[[u32; 3]]) -> Result<Measured, Mismatch> {
    let found = slice_and_segment(positions, weld, triangles)?;
    let mut skeleton = Skeleton::default();
    place_legs(&found, &mut skeleton)?;
    place_trunk(&found, &mut skeleton)?;
    let arms = place_arms(&found, &mut skeleton)?;
    let angle = arms.angles_deg.iter().sum::<f32>() / arms.angles_deg.len().max(1) as f32;
    let pose = if angle < 25.0 {
        Pose::T
    } else if angle < 65.0 {
        Pose::A
    } else {
        Pose::ArmsDown
    };
    let measurements = measurements(&found, &skeleton, &arms.upper_arm_thickness);
    Ok(Measured {
        pose,
        landmarks: Landmarks { crotch_m: found.crotch_y, armpit_m: found.armpit_y, neck_m: found.neck_y },
        measurements,
        skeleton,
        parts: found.parts,
    })
}

/// Slices the body, finds the crotch, the neck and the armpits, and gives each vertex its
/// part.
fn slice_and_segment<'a>(
    positions: &'a [Vec3],
    weld: &'a [u32],
    triangles: &'a [[u32; 3]],
) -> Result<Found<'a>, Mismatch> {
    let mut in_body = vec![false; positions.len()];
    for t in triangles {
        for &v in t {
            in_body[v as usize] = true;
        }
    }
    let height =
        positions.iter().zip(&in_body).filter(|(_, b)| **b).map(|(p, _)| p.y).fold(f32::NEG_INFINITY, f32::max);
    if height.is_nan() || height <= 0.0 {
        return Err(none_found("a body with height"));
    }
    // No finer than half the mesh's typical edge: finer slices only repeat each other.
    let edge = triangles
        .iter()
        .step_by((triangles.len() / 2000).max(1))
        .map(|t| positions[t[0] as usize].distance(positions[t[1] as usize]))
        .sum::<f32>()
        / triangles.len().clamp(1, 2000) as f32;
    let count = ((2.0 * height / edge.max(1e-6)) as usize).clamp(MIN_SLICES, MAX_SLICES);
    let dy = height / count as f32;
    let ys: Vec<f32> = (0..count).map(|k| (k as f32 + 0.5) * dy).collect();
    let slices = Slices { dy, sections: slice::horizontal(positions, weld, triangles, &ys) };

    let legs = track_legs(&slices, height)?;
    let crotch_k = legs.crotch;
    let crotch_y = slices.y(crotch_k) - dy / 2.0;
    let central_k: Vec<Option<usize>> = slices.sections.iter().map(|s| spanning(&s.contours, 0.0)).collect();
    let central = central(&slices, &central_k);
    let neck_k = (slices.index(0.75 * height)..=slices.index(0.95 * height))
        .filter_map(|k| central[k].map(|c| (k, c.girth)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(k, _)| k)
        .ok_or(none_found("a neck section between 75% and 95% of the height"))?;
    let neck_y = slices.y(neck_k);
    let armpit_k = find_armpits(&slices, &central, crotch_k, neck_k, height)?;
    let armpit_y = slices.y(armpit_k) + dy / 2.0;
    let torso_at_armpit = central[armpit_k].ok_or(none_found("a torso at the armpits"))?.clone();

    let tol = 0.004 * height;
    let parts: Vec<Option<Part>> = positions
        .iter()
        .zip(&in_body)
        .map(|(p, &inside)| {
            inside.then(|| classify(*p, &slices, &central, &legs, crotch_y, armpit_y, neck_y, &torso_at_armpit, tol))
        })
        .collect();
    drop(central);
    Ok(Found {
        positions,
        weld,
        triangles,
        height,
        slices,
        legs,
        central_k,
        crotch_y,
        armpit_y,
        neck_y,
        torso_at_armpit,
        parts,
    })
}

/// Hip, knee, ankle, ball and toe tip of each leg, from horizontal leg sections.
fn place_legs(found: &Found<'_>, skeleton: &mut Skeleton) -> Result<(), Mismatch> {
    let (slices, height, crotch_y) = (&found.slices, found.height, found.crotch_y);
    let hip_y = fraction::HIP * crotch_y;
    let leg_at = |side: usize, y: f32| -> Option<Vec3> {
        let k = slices.index(y);
        let c = found.legs.contours.get(k).and_then(|pair| pair[side].clone()).or_else(|| {
            // Below the shin the feet are found by side.
            let sign = if side == 0 { 1.0 } else { -1.0 };
            slices.sections[k].contours.iter().find(|c| c.centre().x * sign > 0.0).cloned()
        })?;
        Some(to_3d(&c, y))
    };
    for (side, body_side) in Side::BOTH.into_iter().enumerate() {
        let leg = BodyJoint::leg(body_side);
        let below_crotch = crotch_y - 0.02 * height;
        let thigh = leg_at(side, below_crotch).ok_or(none_found("a thigh section below the crotch"))?;
        skeleton.set(leg.upper_leg, Vec3::new(thigh.x, hip_y, thigh.z));
        let knee = leg_at(side, fraction::KNEE * crotch_y).ok_or(none_found("a leg section at the knee"))?;
        skeleton.set(leg.lower_leg, knee);
        let ankle = leg_at(side, fraction::ANKLE * height).ok_or(none_found("a leg section at the ankle"))?;
        skeleton.set(leg.foot, ankle);
        let part = if side == 0 { Part::LeftLeg } else { Part::RightLeg };
        let (toes, tip) =
            foot(found.positions, &found.parts, part, height).ok_or(none_found("a foot on the floor"))?;
        skeleton.set(leg.toes, toes);
        skeleton.set(leg.tip, tip);
    }
    Ok(())
}

/// Hips, spine, chest, neck, head and the crown, on the torso's centre line.
fn place_trunk(found: &Found<'_>, skeleton: &mut Skeleton) -> Result<(), Mismatch> {
    let (height, neck_y) = (found.height, found.neck_y);
    let hips_y = fraction::HIP * found.crotch_y + 0.015 * height;
    let hips = found.centre_at(hips_y).ok_or(none_found("a pelvis section"))?;
    skeleton.set(BodyJoint::Hips, hips);
    let neck_base = neck_y - 0.01 * height;
    let at = |y: f32, what: &'static str| found.centre_at(y).ok_or(none_found(what));
    skeleton.set(BodyJoint::Spine, at(hips_y + 0.35 * (neck_base - hips_y), "a spine section")?);
    skeleton.set(BodyJoint::Chest, at(hips_y + 0.70 * (neck_base - hips_y), "a chest section")?);
    skeleton.set(BodyJoint::Neck, at(neck_base, "a neck section")?);
    skeleton.set(BodyJoint::Head, at(neck_y + 0.05 * height, "a head section")?);
    let top =
        found.slices.sections.last().and_then(|s| s.contours.first()).map(|c| c.centre()).unwrap_or(Vec2::ZERO);
    skeleton.set(BodyJoint::HeadTop, Vec3::new(top.x, height, top.y));
    Ok(())
}

/// What placing the arms measured on the way.
struct ArmFigures {
    /// Per arm, the shoulder-to-wrist angle below horizontal, degrees.
    angles_deg: Vec<f32>,
    /// Per arm, the upper arm's thickness near its root.
    upper_arm_thickness: Vec<f32>,
}

/// Clavicle, shoulder, elbow, wrist and fingertip of each arm, from sections across the
/// arm's own axis.
fn place_arms(found: &Found<'_>, skeleton: &mut Skeleton) -> Result<ArmFigures, Mismatch> {
    let (positions, weld, height, armpit_y, neck_y) =
        (found.positions, found.weld, found.height, found.armpit_y, found.neck_y);
    let central = found.central();
    let torso_at_armpit = &found.torso_at_armpit;
    let mut figures = ArmFigures { angles_deg: Vec::new(), upper_arm_thickness: Vec::new() };
    for (side, body_side) in Side::BOTH.into_iter().enumerate() {
        let sign = body_side.sign();
        let part = if side == 0 { Part::LeftArm } else { Part::RightArm };
        // The torso's side a little below the armpit, clear of where the arm blends in.
        let side_section = central[found.slices.index(armpit_y - 0.02 * height)].unwrap_or(torso_at_armpit);
        let edge = if side == 0 { side_section.max.x } else { side_section.min.x };
        let shoulder_joint = Vec3::new(
            edge - sign * fraction::SHOULDER_INSET * height,
            (fraction::SHOULDER * height).max(armpit_y + 0.01 * height),
            torso_at_armpit.centre().y,
        );
        let arm = Arm::new(positions, found.triangles, &found.parts, part).ok_or_else(|| {
            Mismatch::new(format!("a {} arm", side_name(body_side)), "too few vertices lateral to the torso")
        })?;
        let tip = arm.farthest_from(positions, shoulder_joint);
        // The shoulder joint lies on the upper arm's own axis: extend the centre line of two
        // sections near the arm's root back to the torso's side (or, for an arm that hangs,
        // up to just above the armpit).
        // A hanging arm's section above the armpit is cut off where it joins the torso, so
        // its sections are taken below the armpit.
        let steep = tip.y < shoulder_joint.y && (tip - shoulder_joint).normalize().y < -0.85;
        let f1 = if steep {
            ((shoulder_joint.y - armpit_y) / (shoulder_joint.y - tip.y) + 0.03).clamp(0.22, 0.5)
        } else {
            0.22
        };
        let shoulder_joint = match (
            arm.centre_across(positions, weld, shoulder_joint, tip, f1),
            arm.centre_across(positions, weld, shoulder_joint, tip, f1 + 0.14),
        ) {
            (Some(a), Some(b)) if (b - a).length() > 0.0 => {
                let dir = (b - a).normalize();
                // Held out, the axis meets the torso's side; hanging, it is followed up to
                // the shoulder's anthropometric height.
                let t = if dir.x.abs() > 0.5 {
                    (shoulder_joint.x - a.x) / dir.x
                } else {
                    (fraction::SHOULDER * height - a.y) / dir.y.min(-1e-3)
                };
                a + dir * t
            }
            _ => shoulder_joint,
        };
        let tip = arm.farthest_from(positions, shoulder_joint);
        let along = |f: f32, what: &'static str| {
            arm.centre_across(positions, weld, shoulder_joint, tip, f)
                .ok_or_else(|| Mismatch::new(format!("a {} arm section at the {what}", side_name(body_side)), "none"))
        };
        let elbow = along(fraction::ELBOW, "elbow")?;
        let wrist = along(fraction::WRIST, "wrist")?;
        if let Some(t) = arm.thickness_across(positions, weld, shoulder_joint, tip, 0.15) {
            figures.upper_arm_thickness.push(t);
        }
        let d = wrist - shoulder_joint;
        figures.angles_deg.push((-d.y).atan2(Vec2::new(d.x, d.z).length()).to_degrees());
        let clavicle_y = neck_y - 0.04 * height;
        let clavicle = found.centre_at(clavicle_y).unwrap_or(Vec3::new(0.0, clavicle_y, 0.0));
        let joints = BodyJoint::arm(body_side);
        skeleton.set(joints.shoulder, Vec3::new(sign * 0.016 * height, clavicle_y, clavicle.z));
        skeleton.set(joints.upper_arm, shoulder_joint);
        skeleton.set(joints.lower_arm, elbow);
        skeleton.set(joints.hand, wrist);
        skeleton.set(joints.tip, tip);
    }
    Ok(figures)
}

fn side_name(side: Side) -> &'static str {
    match side {
        Side::Left => "left",
        Side::Right => "right",
    }
}

/// The measurements an apparel user expects, from the skeleton and the torso's sections.
fn measurements(found: &Found<'_>, skeleton: &Skeleton, upper_arm_thickness: &[f32]) -> Measurements {
    let (height, crotch_y, armpit_y) = (found.height, found.crotch_y, found.armpit_y);
    let central = found.central();
    let get = |j: BodyJoint| skeleton.get(j);
    let segments_m: BTreeMap<String, f32> = BodyJoint::ALL
        .into_iter()
        .filter_map(|child| child.parent().map(|p| (format!("{p}-{child}"), get(p).distance(get(child)))))
        .collect();
    let limb = |a: BodyJoint, b: BodyJoint, c: BodyJoint| get(a).distance(get(b)) + get(b).distance(get(c));
    let torso_girth = |from: f32, to: f32, pick_max: bool| {
        let girths = (found.slices.index(from)..=found.slices.index(to)).filter_map(|k| central[k].map(|c| c.girth));
        if pick_max {
            girths.fold(0.0, f32::max)
        } else {
            girths.fold(f32::INFINITY, f32::min)
        }
    };
    let waist_from = crotch_y + 0.1 * height;
    let waist_to = (armpit_y - 0.08 * height).max(waist_from);
    let arm = |s: Side| {
        let a = BodyJoint::arm(s);
        limb(a.upper_arm, a.lower_arm, a.hand)
    };
    let leg = |s: Side| {
        let l = BodyJoint::leg(s);
        limb(l.upper_leg, l.lower_leg, l.foot)
    };
    Measurements {
        stature_m: height,
        shoulder_width_m: get(BodyJoint::LeftUpperArm).distance(get(BodyJoint::RightUpperArm))
            + upper_arm_thickness.iter().sum::<f32>() / upper_arm_thickness.len().max(1) as f32,
        chest_girth_m: central[found.slices.index(armpit_y - 0.03 * height)].map_or(0.0, |c| c.girth),
        waist_girth_m: torso_girth(waist_from, waist_to, false),
        hip_girth_m: torso_girth(crotch_y + 0.01 * height, waist_from, true),
        inseam_m: crotch_y,
        arm_length_m: (arm(Side::Left) + arm(Side::Right)) / 2.0,
        leg_length_m: (leg(Side::Left) + leg(Side::Right)) / 2.0,
        segments_m,
    }
}

/// The two legs from the shins up to the crotch.
struct Legs {
    /// Per slice, the left and right leg contours (from the shin to below the crotch).
    contours: Vec<[Option<Contour>; 2]>,
    /// The first slice where the legs are one contour.
    crotch: usize,
}

fn track_legs(slices: &Slices, height: f32) -> Result<Legs, Mismatch> {
    let start = slices.index(fraction::SHIN * height);
    let shin = &slices.sections[start].contours;
    let side = |sign: f32| shin.iter().filter(|c| c.centre().x * sign > 0.0).max_by(|a, b| a.girth.total_cmp(&b.girth));
    let (Some(left), Some(right)) = (side(1.0), side(-1.0)) else {
        return Err(Mismatch::new(
            format!("two legs at {:.0}% of the height", 100.0 * fraction::SHIN),
            format!("{} contours", shin.len()),
        ));
    };
    let mut contours: Vec<[Option<Contour>; 2]> = vec![[None, None]; slices.sections.len()];
    let mut prev = [left.clone(), right.clone()];
    contours[start] = [Some(left.clone()), Some(right.clone())];
    let reach = 0.03 * height;
    for k in start + 1..slices.sections.len() {
        let here = &slices.sections[k].contours;
        let pick = |p: &Contour| {
            here.iter()
                .enumerate()
                .filter(|(_, c)| c.spans(p.centre().x, reach) && c.centre().distance(p.centre()) < 0.25 * height)
                .max_by(|a, b| a.1.girth.total_cmp(&b.1.girth))
                .map(|(i, _)| i)
        };
        let (Some(l), Some(r)) = (pick(&prev[0]), pick(&prev[1])) else {
            return Err(Mismatch::new(
                "the legs to continue up to a crotch",
                format!("no leg section at {:.2} m", slices.y(k)),
            ));
        };
        if l == r || k as f32 * slices.dy > 0.65 * height {
            return Ok(Legs { contours, crotch: k });
        }
        prev = [here[l].clone(), here[r].clone()];
        contours[k] = [Some(here[l].clone()), Some(here[r].clone())];
    }
    Err(Mismatch::new("the legs to meet at a crotch", "they never do"))
}

/// The armpit slice: scanning down from the shoulders, the first slice where arm contours
/// stand apart on both sides of the torso, or where the torso narrows sharply (arms held out
/// above it, as in a T-pose).
fn find_armpits(
    slices: &Slices,
    central: &[Option<&Contour>],
    crotch: usize,
    neck: usize,
    height: f32,
) -> Result<usize, Mismatch> {
    let shoulder_from = slices.index(slices.y(neck) - 0.15 * height);
    let (widest_k, widest) = (shoulder_from..=neck)
        .filter_map(|k| central[k].map(|c| (k, c.width())))
        .fold((neck, 0.0), |best, (k, w)| if w > best.1 { (k, w) } else { best });
    // Arms held out (T-pose, or nearly) make the shoulder section far wider than any torso;
    // then the armpit is where the width drops. Otherwise the arms hang beside the torso and
    // the armpit is where their contours stand apart from it.
    let arms_out = widest > 0.6 * height;
    for k in (crotch + 1..=widest_k).rev() {
        let Some(torso) = central[k] else { continue };
        if arms_out {
            if torso.width() < 0.4 * widest {
                // Below the arms the section still narrows through the underarm; the armpit
                // is where it stops narrowing.
                let mut k = k;
                while k > crotch + 1 {
                    match (central[k], central[k - 1]) {
                        (Some(a), Some(b)) if b.width() < a.width() - 0.001 * height => k -= 1,
                        _ => break,
                    }
                }
                return Ok(k);
            }
            continue;
        }
        let contours = &slices.sections[k].contours;
        let min_girth = 0.03 * height;
        let left = contours.iter().any(|c| c.girth > min_girth && c.min.x > torso.max.x);
        let right = contours.iter().any(|c| c.girth > min_girth && c.max.x < torso.min.x);
        if left && right {
            return Ok(k);
        }
    }
    Err(Mismatch::new(
        "arms that leave the torso below the shoulders",
        "none (are the arms pressed to the body?)",
    ))
}

#[allow(clippy::too_many_arguments)]
fn classify(
    p: Vec3,
    slices: &Slices,
    central: &[Option<&Contour>],
    legs: &Legs,
    crotch_y: f32,
    armpit_y: f32,
    neck_y: f32,
    torso_at_armpit: &Contour,
    tol: f32,
) -> Part {
    let k = slices.index(p.y);
    let lateral = |lo: f32, hi: f32, fallback: Part| {
        if p.x > hi + tol {
            Part::LeftArm
        } else if p.x < lo - tol {
            Part::RightArm
        } else {
            fallback
        }
    };
    if p.y >= neck_y {
        Part::Head
    } else if p.y >= armpit_y {
        lateral(torso_at_armpit.min.x, torso_at_armpit.max.x, Part::Torso)
    } else if p.y >= crotch_y {
        match central[k] {
            Some(c) => lateral(c.min.x, c.max.x, Part::Torso),
            None => Part::Torso,
        }
    } else {
        match legs.contours.get(k) {
            Some([Some(l), Some(r)]) => {
                if l.spans(p.x, tol) {
                    Part::LeftLeg
                } else if r.spans(p.x, tol) {
                    Part::RightLeg
                } else {
                    let inner = lateral(r.min.x, l.max.x, Part::Torso);
                    match inner {
                        Part::Torso if p.x >= 0.0 => Part::LeftLeg,
                        Part::Torso => Part::RightLeg,
                        arm => arm,
                    }
                }
            }
            _ if p.x >= 0.0 => Part::LeftLeg,
            _ => Part::RightLeg,
        }
    }
}

/// The ball of the foot and the toe tip, from the leg's vertices near the floor.
fn foot(positions: &[Vec3], parts: &[Option<Part>], part: Part, height: f32) -> Option<(Vec3, Vec3)> {
    let sole: Vec<Vec3> = positions
        .iter()
        .zip(parts)
        .filter(|(p, q)| **q == Some(part) && p.y < 0.04 * height)
        .map(|(p, _)| *p)
        .collect();
    let tip = *sole.iter().max_by(|a, b| a.z.total_cmp(&b.z))?;
    let heel = sole.iter().map(|p| p.z).fold(f32::INFINITY, f32::min);
    let ball_z = heel + fraction::BALL * (tip.z - heel);
    let near: Vec<&Vec3> = sole.iter().filter(|p| (p.z - ball_z).abs() < 0.01 * height).collect();
    let (lo, hi) = near.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), p| (lo.min(p.x), hi.max(p.x)));
    let x = if lo <= hi { (lo + hi) / 2.0 } else { tip.x };
    Some((Vec3::new(x, 0.02 * height, ball_z), tip))
}

/// One arm's vertices and triangles.
struct Arm {
    vertices: Vec<u32>,
    triangles: Vec<[u32; 3]>,
}

impl Arm {
    fn new(positions: &[Vec3], triangles: &[[u32; 3]], parts: &[Option<Part>], part: Part) -> Option<Arm> {
        let vertices: Vec<u32> = (0..positions.len() as u32).filter(|&v| parts[v as usize] == Some(part)).collect();
        // Triangles with any vertex on the arm: a low-poly arm may be a few long faces whose
        // shoulder ends lie on the torso.
        let triangles: Vec<[u32; 3]> =
            triangles.iter().filter(|t| t.iter().any(|&v| parts[v as usize] == Some(part))).copied().collect();
        (vertices.len() >= 8 && !triangles.is_empty()).then_some(Arm { vertices, triangles })
    }

    fn farthest_from(&self, positions: &[Vec3], from: Vec3) -> Vec3 {
        self.vertices
            .iter()
            .map(|&v| positions[v as usize])
            .max_by(|a, b| a.distance_squared(from).total_cmp(&b.distance_squared(from)))
            .unwrap_or(from)
    }

    /// The section across the shoulder-to-tip axis at fraction `f` of the way, and the
    /// contour nearest the axis.
    fn section_across(
        &self,
        positions: &[Vec3],
        weld: &[u32],
        from: Vec3,
        to: Vec3,
        f: f32,
    ) -> Option<(Plane, Contour)> {
        let plane = Plane::across(from.lerp(to, f), to - from);
        let s = slice::section(positions, weld, &self.triangles, plane);
        let c = s.contours.into_iter().min_by(|a, b| a.centre().length().total_cmp(&b.centre().length()))?;
        Some((plane, c))
    }

    fn centre_across(&self, positions: &[Vec3], weld: &[u32], from: Vec3, to: Vec3, f: f32) -> Option<Vec3> {
        self.section_across(positions, weld, from, to, f).map(|(plane, c)| plane.to_3d(c.centre()))
    }

    fn thickness_across(&self, positions: &[Vec3], weld: &[u32], from: Vec3, to: Vec3, f: f32) -> Option<f32> {
        self.section_across(positions, weld, from, to, f).map(|(_, c)| c.girth / std::f32::consts::PI)
    }
}
