//! Cut and corrupted inputs end in `Ok` or a clean error with a line inside the file, never a
//! panic.

use bvh2gltf::bvh::parse_reader;

use crate::util::root;

/// A small deterministic generator (xorshift64*), so failures reproduce.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

fn samples() -> Vec<(String, Vec<u8>)> {
    let mut files = vec![
        ("samples/dance.bvh".to_owned(), std::fs::read(root().join("samples/dance.bvh")).unwrap()),
        (
            "tests/data/absolute_positions.bvh".to_owned(),
            std::fs::read(root().join("tests/data/absolute_positions.bvh")).unwrap(),
        ),
    ];
    // The hierarchy is where the grammar lives: keep a short copy of the dance, so every cut
    // inside it is tried.
    let dance = String::from_utf8(files[0].1.clone()).unwrap();
    let short: String = dance.lines().take_while(|l| !l.starts_with("Frame Time")).collect::<Vec<_>>().join("\n");
    let first_frames: Vec<&str> = dance.lines().skip_while(|l| !l.starts_with("Frame Time")).take(4).collect();
    files.push(("dance, 3 frames".to_owned(), format!("{short}\n{}\n", first_frames.join("\n")).into_bytes()));
    files
}

/// Parses and checks the result: Ok, or an error whose line lies within the input.
fn parse_checked(name: &str, bytes: &[u8]) {
    let lines = bytes.split(|&b| b == b'\n' || b == b'\r').count().max(1);
    match parse_reader(bytes, Some(bytes.len() as u64)) {
        Ok(bvh) => {
            assert_eq!(bvh.motion.values.len(), bvh.motion.frame_count() * bvh.motion.channel_count, "{name}");
            assert!(bvh.motion.values.iter().all(|v| v.is_finite()), "{name}");
        }
        Err(e) => assert!(e.line >= 1 && e.line <= lines, "{name}: error line {} of {lines}: {}", e.line, e.kind),
    }
}

#[test]
fn every_cut_ends_cleanly() {
    for (name, bytes) in samples() {
        let step = (bytes.len() / 3000).max(1);
        for cut in (0..bytes.len()).step_by(step) {
            parse_checked(&format!("{name} cut at {cut}"), &bytes[..cut]);
        }
    }
}

#[test]
fn random_byte_flips_end_cleanly() {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let specials = [b'{', b'}', b'\n', b'\r', b'\t', b' ', b'-', b'.', b'e', b'0', 0, 0xff, b'N'];
    for (name, bytes) in samples() {
        for trial in 0..400 {
            let mut corrupt = bytes.clone();
            for _ in 0..1 + rng.below(4) {
                let at = rng.below(corrupt.len());
                corrupt[at] = if rng.below(2) == 0 { specials[rng.below(specials.len())] } else { rng.next() as u8 };
            }
            parse_checked(&format!("{name} trial {trial}"), &corrupt);
        }
    }
}
