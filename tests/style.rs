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
