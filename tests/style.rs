//! The crate's sources are formatted with `cargo fmt` (rustfmt.toml): a test, so that
//! `cargo test --release`, the README's and CI's one command, checks it too.
use std::process::Command;

#[test]
fn sources_are_formatted_by_cargo_fmt() {
    let out = Command::new(env!("CARGO"))
        .args(["fmt", "--check"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cannot run cargo fmt (install rustfmt: `rustup component add rustfmt`)");
    let diff = String::from_utf8_lossy(&out.stdout);
    let files: Vec<&str> = diff.lines().filter_map(|l| l.strip_prefix("Diff in ")).collect();
    assert!(
        out.status.success(),
        "run `cargo fmt`: {} place(s) differ from rustfmt.toml's style, first {:?}\n{}",
        files.len(),
        files.first(),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// `cargo clippy --all-targets -- -D warnings`, in a target folder of its own: the
/// test binary runs inside `cargo test`, which holds the lock on the main one.
#[test]
fn clippy_finds_nothing_to_warn_about() {
    let root = env!("CARGO_MANIFEST_DIR");
    let out = Command::new(env!("CARGO"))
        .args(["clippy", "--all-targets", "--quiet", "--target-dir", "target/clippy", "--", "-D", "warnings"])
        .current_dir(root)
        .output()
        .expect("cannot run cargo clippy (install it: `rustup component add clippy`)");
    assert!(out.status.success(), "cargo clippy --all-targets -- -D warnings:\n{}", String::from_utf8_lossy(&out.stderr));
}

/// No source file over 1 500 lines: a file holds one concept (a stage, a type and
/// its methods), and one that grows past that is split into a folder of stages.
#[test]
fn no_source_file_is_over_1500_lines() {
    fn rust_files(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
        for entry in std::fs::read_dir(dir).into_iter().flatten().flatten() {
            let p = entry.path();
            if p.is_dir() {
                rust_files(&p, out);
            } else if p.extension().is_some_and(|e| e == "rs") {
                out.push(p);
            }
        }
    }
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    for dir in ["src", "tests", "benches", "examples", "fuzz/fuzz_targets"] {
        rust_files(&root.join(dir), &mut files);
    }
    assert!(files.len() > 50, "found only {} source files under {}", files.len(), root.display());
    let long: Vec<String> = files
        .iter()
        .filter_map(|p| {
            let n = std::fs::read_to_string(p).ok()?.lines().count();
            (n > 1500).then(|| format!("{} ({n} lines)", p.strip_prefix(root).unwrap_or(p).display()))
        })
        .collect();
    assert!(long.is_empty(), "split these into stage files: {long:?}");
}
