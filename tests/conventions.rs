//! The workspace's conventions, checked so they stay: every crate's Cargo `description` is
//! the first line of its crate doc, every crate takes the workspace lints, and every crate's
//! integration tests are one binary (`tests/main.rs` + modules).

use std::path::Path;

fn crates() -> Vec<std::path::PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut out: Vec<_> = std::fs::read_dir(&root)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.join("Cargo.toml").is_file())
        .collect();
    out.sort();
    assert!(out.len() >= 8, "expected the 8 crates, found {out:?}");
    out
}

#[test]
fn every_crate_says_what_it_owns_takes_the_workspace_lints_and_has_one_test_binary() {
    let mut problems = Vec::new();
    for dir in crates() {
        let name = dir.file_name().unwrap().to_string_lossy().to_string();
        let manifest = std::fs::read_to_string(dir.join("Cargo.toml")).unwrap();
        let description = manifest
            .lines()
            .find_map(|l| l.strip_prefix("description = \""))
            .map(|d| d.trim_end_matches('"').to_string());
        let doc_file = ["src/lib.rs", "src/main.rs"]
            .iter()
            .map(|f| dir.join(f))
            .find(|p| p.is_file())
            .unwrap();
        let text = std::fs::read_to_string(&doc_file).unwrap();
        let first = text.lines().next().unwrap_or("").trim_start_matches("//! ");
        match &description {
            Some(d) if d == first => {}
            _ => problems.push(format!(
                "{name}: description {description:?} is not the first line of {} ({first:?})",
                doc_file.display()
            )),
        }
        if !manifest.contains("[lints]\nworkspace = true") {
            problems.push(format!("{name}: no `[lints] workspace = true`"));
        }
        let has_tests = dir.join("tests").is_dir() || manifest.contains("[[test]]");
        if has_tests
            && !(manifest.contains("autotests = false")
                && manifest.contains("[[test]]\nname = \"main\""))
        {
            problems.push(format!(
                "{name}: integration tests are not one `main` binary (autotests = false)"
            ));
        }
    }
    assert!(problems.is_empty(), "{problems:#?}");
}
