//! Every corpus motion reads without flags, with the facts the corpus README states, and
//! poses every frame to finite positions.

use bvh2gltf::bvh::{self, analyze, pose};

use crate::util::{corpus, corpus_motions};

/// (file, joints, End Sites, frames read, frame time, up axis): the corpus README's table.
const FACTS: &[(&str, usize, usize, usize, f64, &str)] = &[
    ("biovision_boxing_toes.bvh", 21, 5, 3070, 0.01, "+y"),
    ("cmu_max_131_01.bvh", 31, 7, 994, 0.0083333, "+y"),
    ("cmu_mb2010_walk_crlf.bvh", 31, 7, 344, 0.0083333, "+y"),
    ("makehuman_legacy_walk1.bvh", 75, 16, 14, 0.041667, "+z"),
    ("makehuman_tpose.bvh", 173, 49, 1, 0.041667, "+z"),
];

#[test]
fn corpus_motions_read_with_their_facts() {
    let Some(dir) = corpus("corpus_motions_read_with_their_facts") else { return };
    let files = corpus_motions(&dir);
    assert_eq!(files.len(), FACTS.len(), "corpus motions changed: {files:?}");
    for path in files {
        let name = path.file_name().unwrap().to_str().unwrap();
        let &(_, joints, sites, frames, frame_time, up) =
            FACTS.iter().find(|f| f.0 == name).unwrap_or_else(|| panic!("no facts for {name}"));
        let bvh = bvh::read(&path).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(bvh.joints.len(), joints, "{name}");
        assert_eq!(bvh.end_sites.len(), sites, "{name}");
        assert_eq!(bvh.motion.frame_count(), frames, "{name}");
        crate::assert_close!(bvh.motion.frame_time_secs, frame_time, 1e-9, "{name}");
        assert_eq!(analyze::up_axis(&bvh).0.to_string(), up, "{name}");
        let warnings: Vec<String> = bvh.warnings.iter().map(ToString::to_string).collect();
        if name == "biovision_boxing_toes.bvh" {
            assert_eq!(warnings, ["the header declares 3069 frames but 3070 complete frame lines follow; using 3070"]);
        } else {
            assert!(warnings.is_empty(), "{name}: {warnings:?}");
        }
        let reading = analyze::position_reading(&bvh).reading;
        assert_eq!(reading, bvh::PositionReading::Displacement, "{name}");
        let mut world = Vec::new();
        for f in 0..bvh.motion.frame_count() {
            pose::world_transforms(&bvh, bvh.motion.frame(f), reading, &mut world);
            assert!(world.iter().all(|t| t.translation.is_finite() && t.rotation.is_normalized()), "{name} frame {f}");
        }
        println!("corpus {name}: {joints} joints, {frames} frames, up {up}");
    }
}

/// The CMU 3ds Max conversion mixes rotation orders within one file.
#[test]
fn mixed_rotation_orders_are_kept_per_joint() {
    let Some(dir) = corpus("mixed_rotation_orders_are_kept_per_joint") else { return };
    let bvh = bvh::read(&dir.join("motions/cmu_max_131_01.bvh")).unwrap();
    let orders: std::collections::BTreeSet<String> = bvh
        .joints
        .iter()
        .map(|j| j.channels.iter().rev().take(3).rev().map(ToString::to_string).collect::<Vec<_>>().join(" "))
        .collect();
    assert!(orders.len() >= 2, "{orders:?}");
}

/// Every corpus body measures without flags, with the units, axes and pose its README gives.
#[test]
fn corpus_bodies_are_detected() {
    let Some(dir) = corpus("corpus_bodies_are_detected") else { return };
    let facts = [
        ("makehuman_hm08_base.obj", "dm", "A", 154),
        ("makehuman_proxy741.obj", "dm", "A", 1),
        ("rigged_figure_bindpose_derived.obj", "m", "A", 1),
        ("smpl_male_tpose.obj", "m", "T", 1),
        ("smplx_neutral.obj", "m", "T", 3),
    ];
    for (name, units, pose, pieces) in facts {
        let (_, s) = bvh2gltf::scan::survey(&dir.join("bodies").join(name), Default::default())
            .unwrap_or_else(|e| panic!("{e}"));
        let got = (s.units.name(), s.up.to_string(), s.front.to_string(), format!("{:?}", s.pose), s.components.len());
        let pose_name = if pose == "T" { "T" } else { "A" };
        assert_eq!(got, (units, "+y".to_owned(), "+z".to_owned(), pose_name.to_owned(), pieces), "{name}");
        assert!((1.4..2.0).contains(&s.stature_m), "{name}: {}", s.stature_m);
        println!("corpus {name}: {units}, +y up, +z front, {pose}-pose, {pieces} pieces, stature {:.3} m", s.stature_m);
    }
}
