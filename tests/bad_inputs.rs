//! Every file under `tests/bad/` fails with exit 2 and the exact first line of its
//! `.expected` file.

use crate::util::{root, run};

#[test]
fn every_bad_bvh_fails_with_its_message() {
    let dir = root().join("tests/bad/bvh");
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n.ends_with(".bvh"))
        .collect();
    names.sort();
    assert!(names.len() >= 25, "only {} bad files", names.len());
    let mut failures = Vec::new();
    for name in &names {
        let path = format!("tests/bad/bvh/{name}");
        let expected_path = dir.join(name.replace(".bvh", ".expected"));
        let expected = std::fs::read_to_string(&expected_path)
            .unwrap_or_else(|_| panic!("{} has no .expected file", path));
        let before = std::fs::read(dir.join(name)).unwrap();
        let out = run(&["inspect", &path]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        let first = stderr.lines().next().unwrap_or("");
        if out.status.code() != Some(2) || first != expected.trim_end() || stderr.contains("panicked") {
            failures.push(format!("{path}: exit {:?}\n  got:  {first}\n  want: {}", out.status.code(), expected.trim_end()));
        }
        assert_eq!(std::fs::read(dir.join(name)).unwrap(), before, "{path} was modified");
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
