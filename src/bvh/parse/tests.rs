//! The parser against inline BVH text: every construct it reads, every error it gives.

use super::*;

const TWO_JOINTS: &str = "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n\tJOINT Spine\n\t{\n\t\tOFFSET 0 10 0\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 5 0\n\t\t}\n\t}\n}\nMOTION\nFrames: 2\nFrame Time: 0.5\n";

fn with_frames(frames: &str) -> String {
    format!("{TWO_JOINTS}{frames}")
}

fn err_of(text: &str) -> (usize, ParseErrorKind) {
    let e = parse_str(text).unwrap_err();
    (e.line, e.kind)
}

/// The fast path gives the standard parser's bits wherever it answers.
#[test]
fn plain_decimals_match_the_standard_parser() {
    let mut x = 0x2545_f491_4f6c_dd1du64;
    let mut answered = 0;
    for i in 0..200_000u32 {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        let digits = format!("{}", x % 10u64.pow(1 + i % 15));
        let point = (x >> 40) as usize % (digits.len() + 1);
        let sign = ["", "-", "+"][(x >> 50) as usize % 3];
        let text = format!("{sign}{}.{}", &digits[..point], &digits[point..]);
        let want = text.parse::<f32>().unwrap();
        if let Some(got) = plain_decimal(text.as_bytes()) {
            assert_eq!(got.to_bits(), want.to_bits(), "{text}");
            answered += 1;
        }
    }
    assert!(answered > 190_000, "fast path answered only {answered}");
    for text in ["-0.0000", "0", "-0", "12.", ".5", "+3.25"] {
        assert_eq!(plain_decimal(text.as_bytes()).map(f32::to_bits), text.parse::<f32>().ok().map(f32::to_bits));
    }
    for text in ["", "-", ".", "1e5", "1.2.3", "nan", "1,5", "12345678901234567"] {
        assert_eq!(plain_decimal(text.as_bytes()), None, "{text}");
    }
}

#[test]
fn reads_hierarchy_and_frames() {
    let bvh = parse_str(&with_frames("1 2 3 4 5 6 7 8 9\n-0.0000 1e-05 .5 0 0 0 0 0 0\n")).unwrap();
    assert_eq!(bvh.joints.len(), 2);
    assert_eq!(bvh.joints[1].parent, Some(JointId(0)));
    assert_eq!(bvh.joints[1].offset, Vec3::new(0.0, 10.0, 0.0));
    assert_eq!(bvh.joints[1].first_channel, 6);
    assert_eq!(bvh.end_sites, vec![EndSite { parent: JointId(1), offset: Vec3::new(0.0, 5.0, 0.0) }]);
    assert_eq!(bvh.motion.frame_count(), 2);
    assert_eq!(bvh.motion.frame(1).unwrap()[..3], [0.0, 1e-5, 0.5]);
    assert!(bvh.warnings.is_empty());
}

#[test]
fn frame_count_mismatch_is_a_warning() {
    let bvh = parse_str(&with_frames("1 2 3 4 5 6 7 8 9\n1 2 3 4 5 6 7 8 9\n1 2 3 4 5 6 7 8 9\n")).unwrap();
    assert_eq!(bvh.motion.frame_count(), 3);
    assert_eq!(bvh.warnings, vec![Warning::FrameCount { declared: 2, found: 3 }]);
}

#[test]
fn cut_last_line_is_dropped_with_a_warning() {
    let bvh = parse_str(&with_frames("1 2 3 4 5 6 7 8 9\n1 2 3 4")).unwrap();
    assert_eq!(bvh.motion.frame_count(), 1);
    assert_eq!(bvh.warnings[0], Warning::TruncatedFrame { line: 20, found: 4, expected: 9 });
}

#[test]
fn short_line_in_the_middle_is_an_error() {
    let (line, kind) = err_of(&with_frames("1 2 3 4 5 6 7 8\n1 2 3 4 5 6 7 8 9\n"));
    assert_eq!((line, kind), (19, ParseErrorKind::ValueCount { frame: 0, expected: 9, found: 8 }));
}

#[test]
fn long_line_is_an_error() {
    let (line, kind) = err_of(&with_frames("1 2 3 4 5 6 7 8 9\n1 2 3 4 5 6 7 8 9 10\n"));
    assert_eq!((line, kind), (20, ParseErrorKind::ValueCount { frame: 1, expected: 9, found: 10 }));
}

#[test]
fn nan_and_infinity_are_rejected() {
    for bad in ["nan", "inf", "-infinity", "1e39"] {
        let (line, kind) = err_of(&with_frames(&format!("1 2 3 4 {bad} 6 7 8 9\n")));
        assert_eq!((line, kind), (19, ParseErrorKind::expected("a finite number", format!("{bad:?}"))));
    }
}

#[test]
fn absurd_declared_frames_do_not_allocate() {
    let text = TWO_JOINTS.replace("Frames: 2", "Frames: 18446744073709551615") + "1 2 3 4 5 6 7 8 9\n";
    let bvh = parse_str(&text).unwrap();
    assert_eq!(bvh.motion.frame_count(), 1);
    assert!(bvh.motion.values.capacity() <= 9);
}

#[test]
fn frames_and_frame_time_may_be_glued_or_padded() {
    let text = TWO_JOINTS.replace("Frames: 2\nFrame Time: 0.5", "Frames:1\nFrame Time:    .0083333");
    let bvh = parse_str(&(text + "1 2 3 4 5 6 7 8 9 \n")).unwrap();
    assert!((bvh.motion.frame_time_secs - 0.0083333).abs() < 1e-12);
}

#[test]
fn bad_frame_times() {
    for (bad, found) in [("0", "\"0\""), ("-0.1", "\"-0.1\""), ("NaN", "\"NaN\""), ("x", "\"x\"")] {
        let text = TWO_JOINTS.replace("Frame Time: 0.5", &format!("Frame Time: {bad}"));
        let (line, kind) = err_of(&text);
        assert_eq!(line, 18);
        assert_eq!(kind, ParseErrorKind::expected("a positive frame time in seconds after \"Frame Time:\"", found));
    }
}

#[test]
fn several_roots_and_names_with_punctuation() {
    let text = "HIERARCHY\nROOT mixamorig:Hips\n{\nOFFSET 0 0 0\nCHANNELS 1 Yrotation\n}\nROOT upperleg01.L_2 {\nOFFSET 1 0 0\nCHANNELS 2 Xposition Zrotation\nEnd Site\n{\nOFFSET 0 0 0\n}\n}\nMOTION\nFrames: 1\nFrame Time: 1\n1 2 3\n";
    let bvh = parse_str(text).unwrap();
    assert_eq!(bvh.roots().count(), 2);
    assert_eq!(bvh.joints[1].name, "upperleg01.L_2");
    assert_eq!(bvh.joints[1].first_channel, 1);
}

#[test]
fn deep_nesting_does_not_overflow() {
    let nested = |depth: usize| {
        let mut text = String::from("HIERARCHY\nROOT j\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n");
        for i in 0..depth {
            text.push_str(&format!("JOINT j{i}\n{{\nOFFSET 0 1 0\n"));
        }
        text.push_str(&"}\n".repeat(depth + 1));
        text + "MOTION\nFrames: 1\nFrame Time: 1\n0\n"
    };
    let bvh = parse_str(&nested(60_000)).unwrap();
    assert_eq!(bvh.joints.len(), 60_001);
    assert_eq!(bvh.joints[60_000].parent, Some(JointId(59_999)));
    let err = parse_str(&nested(MAX_JOINTS)).unwrap_err();
    assert_eq!(err.kind, ParseErrorKind::Limit { what: "joints", limit: MAX_JOINTS });
}
