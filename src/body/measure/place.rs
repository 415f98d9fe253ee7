//! Joint placement: each joint at the centre of a contour at its anthropometric position,
//! from what the slicing found: horizontal leg and trunk sections, sections across each
//! arm's own axis for the arms; and the measurements taken from the placed joints.

use std::collections::BTreeMap;

use glam::{Vec2, Vec3};
use rayon::prelude::*;

use super::girdle::{self, Pelvis};
use super::{fraction, none_found, to_3d, Found, JointSource, Measurements, Part};
use crate::body::joint::{BodyJoint, Side, Skeleton};
use crate::body::slice::{self, Contour, Plane};
use crate::error::Mismatch;

/// The joints as they are placed, each with what placed it.
#[derive(Debug, Default)]
pub(super) struct Placement {
    pub(super) skeleton: Skeleton,
    pub(super) sources: BTreeMap<BodyJoint, JointSource>,
}

impl Placement {
    fn set(&mut self, joint: BodyJoint, at: Vec3, landmarks: &[&'static str], rule: String) {
        self.skeleton.set(joint, at);
        self.sources.insert(joint, JointSource { landmarks: landmarks.to_vec(), rule });
    }
}

/// Hip, knee, ankle, ball and toe tip of each leg, from horizontal leg sections; returns
/// the pelvis the hips were placed from.
pub(super) fn place_legs(found: &Found<'_>, placed: &mut Placement) -> Result<Pelvis, Mismatch> {
    let (slices, height, crotch_y) = (&found.slices, found.height, found.crotch_y);
    let leg_at = |side: usize, y: f32| -> Option<Vec3> {
        let k = slices.index(y);
        let c = found.legs.contours.get(k).and_then(|pair| pair[side].clone()).or_else(|| {
            // Below the shin the feet are found by side.
            let sign = if side == 0 { 1.0 } else { -1.0 };
            slices.sections[k].contours.iter().find(|c| c.centre().x * sign > 0.0).cloned()
        })?;
        Some(to_3d(&c, y))
    };
    let below_crotch = crotch_y - 0.02 * height;
    let thigh = |side| leg_at(side, below_crotch).ok_or(none_found("a thigh section below the crotch"));
    let thighs = [thigh(0)?, thigh(1)?];
    let pelvis = girdle::pelvis(found, thighs.map(|t| t.x));
    let hip_depth = found.centre_at(pelvis.hip_y).map_or(thighs[0].z, |c| c.z);
    for (side, body_side) in Side::BOTH.into_iter().enumerate() {
        let leg = BodyJoint::leg(body_side);
        placed.set(
            leg.upper_leg,
            Vec3::new(thighs[side].x, pelvis.hip_y, hip_depth),
            &["crotch", "waist", "thigh sections 2% of stature below the crotch", "torso section at the hip"],
            format!(
                "Bell et al. 1989: {} x the pelvic width below the iliac spines, {} x it from the midline; the \
                 spines {} of the way from the crotch ({crotch_y:.3} m) to the waist ({:.3} m), at {:.3} m; the \
                 pelvic width {:.3} m from the thighs' distance from the midline; over the thigh's centre, at \
                 the torso section's mid-depth",
                girdle::HIP_DISTAL_OF_PW,
                girdle::HIP_LATERAL_OF_PW,
                girdle::SPINES_BETWEEN_CROTCH_AND_WAIST,
                pelvis.waist_y,
                pelvis.spines_y,
                pelvis.width,
            ),
        );
        let knee = leg_at(side, fraction::KNEE * crotch_y).ok_or(none_found("a leg section at the knee"))?;
        placed.set(
            leg.lower_leg,
            knee,
            &["crotch", "leg section at the knee"],
            format!("the leg section's centre at {} x the crotch height", fraction::KNEE),
        );
        let ankle = leg_at(side, fraction::ANKLE * height).ok_or(none_found("a leg section at the ankle"))?;
        placed.set(
            leg.foot,
            ankle,
            &["leg section at the ankle"],
            format!("the leg section's centre at {} of stature", fraction::ANKLE),
        );
        let part = if side == 0 { Part::LeftLeg } else { Part::RightLeg };
        let (toes, tip) = foot(found.positions, &found.parts, part, height).ok_or(none_found("a foot on the floor"))?;
        placed.set(
            leg.toes,
            toes,
            &["sole (the foot's vertices within 4% of stature of the floor)"],
            format!("the sole's middle {} of the way from heel to toe tip, half way up the foot there and at most 2% of stature up", fraction::BALL),
        );
        placed.set(leg.tip, tip, &["sole"], "the middle of the sole's foremost vertices, at the foremost".into());
    }
    Ok(pelvis)
}

/// Hips, spine, chest, neck, head and the crown, on the torso's centre line.
pub(super) fn place_trunk(found: &Found<'_>, pelvis: &Pelvis, placed: &mut Placement) -> Result<(), Mismatch> {
    let (height, neck_y) = (found.height, found.neck_y);
    let hips_y = pelvis.hip_y + 0.015 * height;
    let hips = found.centre_at(hips_y).ok_or(none_found("a pelvis section"))?;
    let centre = |what: &str| format!("the torso section's centre {what}");
    placed.set(
        BodyJoint::Hips,
        hips,
        &["hip joint centres", "pelvis section"],
        centre("1.5% of stature above the hip joint centres"),
    );
    let neck_base = neck_y - 0.01 * height;
    let at = |y: f32, what: &'static str| found.centre_at(y).ok_or(none_found(what));
    let spine = at(hips_y + 0.35 * (neck_base - hips_y), "a spine section")?;
    placed.set(BodyJoint::Spine, spine, &["hips", "neck"], centre("35% of the way from the hips to the neck base"));
    let chest = at(hips_y + 0.70 * (neck_base - hips_y), "a chest section")?;
    placed.set(BodyJoint::Chest, chest, &["hips", "neck"], centre("70% of the way from the hips to the neck base"));
    let neck = at(neck_base, "a neck section")?;
    placed.set(BodyJoint::Neck, neck, &["neck"], centre("1% of stature below the neck (its narrowest section)"));
    // The skull turns on the top of the neck, so the head joint continues the neck's axis
    // rather than sitting in the middle of the face and skull.
    let head = at(neck_y + 0.05 * height, "a head section")?;
    placed.set(
        BodyJoint::Head,
        Vec3::new(head.x, head.y, neck.z),
        &["neck", "head section"],
        "5% of stature above the neck, across from the head section's centre, at the neck section's depth".into(),
    );
    let top = found.slices.sections.last().and_then(|s| s.contours.first()).map(|c| c.centre()).unwrap_or(Vec2::ZERO);
    placed.set(
        BodyJoint::HeadTop,
        Vec3::new(top.x, height, top.y),
        &["crown"],
        "the top section's centre, at stature".into(),
    );
    Ok(())
}

/// What placing the arms measured on the way.
pub(super) struct ArmFigures {
    /// Per arm, the shoulder-to-wrist angle below horizontal, degrees.
    pub(super) angles_deg: Vec<f32>,
    /// Per arm, the upper arm's thickness near its root.
    pub(super) upper_arm_thickness: Vec<f32>,
}

/// Clavicle, shoulder, elbow, wrist and fingertip of each arm, from sections across the
/// arm's own axis.
pub(super) fn place_arms(found: &Found<'_>, placed: &mut Placement) -> Result<ArmFigures, Mismatch> {
    let (positions, weld, height, armpit_y, neck_y) =
        (found.positions, found.weld, found.height, found.armpit_y, found.neck_y);
    let central = found.central();
    let torso_at_armpit = &found.torso_at_armpit;
    let mut figures = ArmFigures { angles_deg: Vec::new(), upper_arm_thickness: Vec::new() };
    // The torso's side a little below the armpit, clear of where the arm blends in.
    let side_section = central[found.slices.index(armpit_y - 0.02 * height)].unwrap_or(torso_at_armpit);
    let edges = [side_section.max.x, side_section.min.x];
    let acromions = [girdle::acromion(found, Side::Left, edges[0]), girdle::acromion(found, Side::Right, edges[1])];
    let shoulder_ys = match acromions {
        [Some(l), Some(r)] => girdle::shoulder_y([l, r]),
        _ => [fraction::SHOULDER * height; 2],
    };
    for (side, body_side) in Side::BOTH.into_iter().enumerate() {
        let sign = body_side.sign();
        let part = if side == 0 { Part::LeftArm } else { Part::RightArm };
        let shoulder_y = shoulder_ys[side];
        // A first guess at the arm's root, to find the fingertip and the arm's axis from.
        let guess = Vec3::new(
            edges[side] - sign * fraction::SHOULDER_INSET * height,
            (fraction::SHOULDER * height).max(armpit_y + 0.01 * height),
            torso_at_armpit.centre().y,
        );
        let arm = Arm::new(positions, found.triangles, &found.parts, part).ok_or_else(|| {
            Mismatch::new(format!("a {} arm", side_name(body_side)), "too few vertices lateral to the torso")
        })?;
        let tip = arm.farthest_from(positions, guess);
        // The root and the shoulder joint lie on the upper arm's own axis, the centre line of
        // two sections near the arm's root. A hanging arm's section above the armpit is cut
        // off where it joins the torso, so its sections are taken below the armpit.
        let steep = tip.y < guess.y && (tip - guess).normalize().y < -0.85;
        let f1 = if steep { ((guess.y - armpit_y) / (guess.y - tip.y) + 0.03).clamp(0.22, 0.5) } else { 0.22 };
        let axis = match (
            arm.centre_across(positions, weld, guess, tip, f1),
            arm.centre_across(positions, weld, guess, tip, f1 + 0.14),
        ) {
            (Some(a), Some(b)) if (b - a).length() > 0.0 => Some((a, (b - a).normalize())),
            _ => None,
        };
        let at_x = |(a, dir): (Vec3, Vec3)| a + dir * ((guess.x - a.x) / dir.x);
        let at_y = |(a, dir): (Vec3, Vec3), y: f32| a + dir * ((y - a.y) / dir.y.min(-1e-3));
        // The arm's root, from which the elbow and the wrist are measured as proportions of
        // the arm: held out, where the axis meets the torso's side; hanging, at the
        // shoulder's anthropometric height.
        let root =
            axis.map_or(guess, |l| if l.1.x.abs() > 0.5 { at_x(l) } else { at_y(l, fraction::SHOULDER * height) });
        // The joint: the axis's point nearest, seen from the front, to where the torso's side
        // (as for the root) meets the glenohumeral height below the acromion. An arm held out
        // level takes its place across from the side, a hanging arm its height, and an arm
        // in between some of each.
        let target = Vec2::new(guess.x, shoulder_y);
        let shoulder_joint = axis.map_or(root, |(a, dir)| {
            let d = Vec2::new(dir.x, dir.y);
            a + dir * ((target - Vec2::new(a.x, a.y)).dot(d) / d.length_squared().max(1e-6))
        });
        let tip = arm.farthest_from(positions, root);
        let along = |f: f32, what: &'static str| {
            arm.centre_across(positions, weld, root, tip, f)
                .ok_or_else(|| Mismatch::new(format!("a {} arm section at the {what}", side_name(body_side)), "none"))
        };
        let elbow = along(fraction::ELBOW, "elbow")?;
        let wrist = along(fraction::WRIST, "wrist")?;
        if let Some(t) = arm.thickness_across(positions, weld, root, tip, 0.15) {
            figures.upper_arm_thickness.push(t);
        }
        let d = wrist - root;
        figures.angles_deg.push((-d.y).atan2(Vec2::new(d.x, d.z).length()).to_degrees());
        let clavicle_y = neck_y - 0.04 * height;
        let clavicle = found.centre_at(clavicle_y).unwrap_or(Vec3::new(0.0, clavicle_y, 0.0));
        let joints = BodyJoint::arm(body_side);
        placed.set(
            joints.shoulder,
            Vec3::new(sign * 0.016 * height, clavicle_y, clavicle.z),
            &["neck"],
            "1.6% of stature from the midline, 4% of stature below the neck, at the torso's depth there".into(),
        );
        placed.set(
            joints.upper_arm,
            shoulder_joint,
            &["armpit", "torso side 2% of stature below the armpit", "acromions", "upper-arm sections"],
            format!(
                "the point of the upper arm's axis (through its sections at {f1:.2} and {:.2} of the way to the \
                 fingertip) nearest, seen from the front, to where the torso's side {} of stature in meets the \
                 glenohumeral height {shoulder_y:.3} m ({})",
                f1 + 0.14,
                fraction::SHOULDER_INSET,
                match acromions {
                    [Some(l), Some(r)] => format!(
                        "Rab et al. 2002: {} x the distance between the acromions ({:.3} m) below the acromion at {:.3} m",
                        girdle::SHOULDER_DROP_OF_BIACROMIAL,
                        l.reach + r.reach,
                        [l, r][side].y
                    ),
                    _ => format!("no acromion found: {} of stature", fraction::SHOULDER),
                }
            ),
        );
        let along_arm =
            |f: f32| format!("the arm section's centre {f} of the way from the arm's root to the fingertip");
        placed.set(joints.lower_arm, elbow, &["arm's root", "fingertip"], along_arm(fraction::ELBOW));
        placed.set(joints.hand, wrist, &["arm's root", "fingertip"], along_arm(fraction::WRIST));
        placed.set(joints.tip, tip, &["arm's root"], "the arm's vertex farthest from the arm's root".into());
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
pub(super) fn measurements(found: &Found<'_>, skeleton: &Skeleton, upper_arm_thickness: &[f32]) -> Measurements {
    let (height, crotch_y, armpit_y) = (found.height, found.crotch_y, found.armpit_y);
    let central = found.central();
    let get = |j: BodyJoint| skeleton.get(j);
    let segments_m: BTreeMap<String, f32> = BodyJoint::ALL
        .into_iter()
        .filter_map(|child| child.parent().map(|p| (format!("{p}-{child}"), get(p).distance(get(child)))))
        .collect();
    let limb = |a: BodyJoint, b: BodyJoint, c: BodyJoint| get(a).distance(get(b)) + get(b).distance(get(c));
    // The hips: the largest torso girth from just above the crotch up to where the waist is
    // looked for.
    let (hip_from, hip_to) = (crotch_y + 0.01 * height, crotch_y + 0.1 * height);
    let hip_girth = (found.slices.index(hip_from)..=found.slices.index(hip_to))
        .filter_map(|k| central[k].map(|c| c.girth))
        .fold(0.0, f32::max);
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
        waist_girth_m: central[found.waist_k()].map_or(f32::INFINITY, |c| c.girth),
        hip_girth_m: hip_girth,
        inseam_m: crotch_y,
        arm_length_m: (arm(Side::Left) + arm(Side::Right)) / 2.0,
        leg_length_m: (leg(Side::Left) + leg(Side::Right)) / 2.0,
        segments_m,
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
    // The front of the toes: the middle of the sole's vertices within 0.5% of stature of
    // its foremost point (a blocky foot's front is a face of several vertices, and which of
    // them a file lists last must not matter).
    if sole.is_empty() {
        return None;
    }
    let front = sole.iter().map(|p| p.z).fold(f32::NEG_INFINITY, f32::max);
    // Distinct positions only: a flat-shaded file repeats each corner once per face.
    let mut toes: Vec<[u32; 3]> =
        sole.iter().filter(|p| p.z >= front - 0.005 * height).map(|p| p.to_array().map(f32::to_bits)).collect();
    toes.sort_unstable();
    toes.dedup();
    let mid =
        toes.iter().fold(Vec3::ZERO, |acc, p| acc + Vec3::from_array(p.map(f32::from_bits))) / toes.len().max(1) as f32;
    let tip = Vec3::new(mid.x, mid.y, front);
    let heel = sole.iter().map(|p| p.z).fold(f32::INFINITY, f32::min);
    let ball_z = heel + fraction::BALL * (tip.z - heel);
    let near: Vec<&Vec3> = sole.iter().filter(|p| (p.z - ball_z).abs() < 0.01 * height).collect();
    let (lo, hi) = near.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), p| (lo.min(p.x), hi.max(p.x)));
    let x = if lo <= hi { (lo + hi) / 2.0 } else { tip.x };
    // Half way up the foot there (where its top is below 4% of stature, the ball sits inside
    // it and not above a low instep), at most 2% of stature up.
    let top = positions
        .iter()
        .zip(parts)
        .filter(|(p, q)| **q == Some(part) && p.y < 0.1 * height && (p.z - ball_z).abs() < 0.01 * height)
        .map(|(p, _)| p.y)
        .fold(f32::NEG_INFINITY, f32::max);
    let y = if top.is_finite() { (0.5 * top).min(0.02 * height) } else { 0.02 * height };
    Some((Vec3::new(x, y, ball_z), tip))
}

/// One arm's vertices and triangles.
struct Arm {
    vertices: Vec<u32>,
    triangles: Vec<[u32; 3]>,
}

impl Arm {
    fn new(positions: &[Vec3], triangles: &[[u32; 3]], parts: &[Option<Part>], part: Part) -> Option<Arm> {
        let vertices: Vec<u32> =
            (0..positions.len() as u32).into_par_iter().filter(|&v| parts[v as usize] == Some(part)).collect();
        // Triangles with any vertex on the arm: a low-poly arm may be a few long faces whose
        // shoulder ends lie on the torso.
        let triangles: Vec<[u32; 3]> =
            triangles.par_iter().filter(|t| t.iter().any(|&v| parts[v as usize] == Some(part))).copied().collect();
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
        let s = slice::sections(positions, weld, &self.triangles, &[plane]).pop()?;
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
