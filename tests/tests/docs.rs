//! Docs that cannot drift from the tree: ARCHITECTURE.md's table of rooms names every source
//! file of the four crates.

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Every `.rs` file under `dir` (relative to the root), recursively.
fn sources(dir: &str, out: &mut Vec<String>) {
    let mut entries: Vec<_> = std::fs::read_dir(root().join(dir)).expect("source dir").filter_map(|e| e.ok()).collect();
    entries.sort_by_key(|e| e.path());
    for e in entries {
        let name = e.file_name().to_string_lossy().into_owned();
        let rel = format!("{dir}/{name}");
        if e.path().is_dir() {
            sources(&rel, out);
        } else if name.ends_with(".rs") {
            out.push(rel);
        }
    }
}

/// Whether a line of the table names `file` (`a/src/b/c.rs`): by its whole path; as `c` in
/// braces after its folder (`a/src/b/{x,c}.rs`); or as its folder in backticks followed by
/// its stem in backticks on the line (`` `a/src/b/` (`x`, `c`) ``), or by the folder alone
/// when the line lists no stems after it (every file of that folder).
fn names(line: &str, file: &str) -> bool {
    let (dir, stem) = file.rsplit_once('/').map(|(d, f)| (format!("{d}/"), f.trim_end_matches(".rs"))).expect("a path");
    if line.contains(file) {
        return true;
    }
    if let Some(i) = line.find(&format!("{dir}{{")) {
        let rest = &line[i + dir.len() + 1..];
        if rest.split('}').next().is_some_and(|list| list.split(',').any(|s| s.trim() == stem)) {
            return true;
        }
    }
    let folder = format!("`{dir}`");
    match line.find(&folder) {
        Some(i) => {
            let after = &line[i + folder.len()..];
            let listed = after.trim_start().starts_with("(`");
            !listed || after.contains(&format!("`{stem}`"))
        }
        None => false,
    }
}

#[test]
fn architecture_lists_every_room() {
    let doc = std::fs::read_to_string(root().join("ARCHITECTURE.md")).expect("ARCHITECTURE.md");
    let table: Vec<&str> = doc.lines().filter(|l| l.starts_with('|')).collect();
    let mut files = Vec::new();
    for c in ["shared/src", "actor/src", "learner/src", "launcher/src"] {
        sources(c, &mut files);
    }
    assert!(files.len() > 100, "{} files", files.len());
    // A crate's root, a binary's main, a folder's mod.rs and its tests.rs are not rooms.
    let rooms = files.iter().filter(|f| !["lib.rs", "main.rs", "mod.rs", "tests.rs"].iter().any(|n| f.ends_with(&format!("/{n}"))));
    let missing: Vec<&String> = rooms.filter(|f| !table.iter().any(|l| names(l, f))).collect();
    assert!(missing.is_empty(), "ARCHITECTURE.md's table does not name: {missing:?}");
}

#[test]
fn the_rule_reads_each_form() {
    assert!(names("| x | `a/src/b.rs` |", "a/src/b.rs"));
    assert!(names("| x | `a/src/{b,c}.rs` |", "a/src/c.rs"));
    assert!(!names("| x | `a/src/{b,c}.rs` |", "a/src/d.rs"));
    assert!(names("| x | `a/src/s/` (`world`, `robot`) |", "a/src/s/robot.rs"));
    assert!(!names("| x | `a/src/s/` (`world`, `robot`) |", "a/src/s/lidar.rs"));
    assert!(names("| x | `a/src/dense/` |", "a/src/dense/gemm.rs"));
}
