//! A mistake in the call is answered at once with exit code 2, before the input is
//! read; `--help` states the defaults the code uses.
mod common;

fn fixture(rel: &str) -> String {
    common::manifest().join("fixtures").join(rel).to_string_lossy().into_owned()
}

#[test]
fn help_states_the_default_tolerance_the_code_uses() {
    let (code, stdout, _) = common::torse(&["fit", "--help"]);
    assert_eq!(code, 0);
    let want = format!("default {:e} of the bounding-box diagonal", torse::tolerance::DEFAULT_FIT_REL);
    assert!(stdout.contains(&want), "fit --help lacks {want:?}:\n{stdout}");
    let readme = std::fs::read_to_string(common::manifest().join("README.md")).unwrap();
    assert!(
        readme.contains(&format!("default {:e} of the bounding-box diagonal", torse::tolerance::DEFAULT_FIT_REL)),
        "README does not state the default tolerance"
    );
}

#[test]
fn usage_mistakes_exit_2_before_the_input_is_read() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = out.to_str().unwrap();
    // a malformed input: were it read, the message would be the reader's
    let broken = fixture("bad/step_infinite_coordinate.step");
    assert!(std::path::Path::new(&broken).exists(), "{broken} missing");
    for (args, want) in [
        (vec!["fit", broken.as_str(), "-o", o, "--tolerance", "0"], "--tolerance 0"),
        (vec!["fit", broken.as_str(), "-o", o, "--tolerance=-1"], "positive length"),
        (vec!["fit", broken.as_str(), "-o", o, "--tolerance", "NaN"], "positive length"),
        (vec!["fit", broken.as_str(), "-o", o, "--sheet-metal", "--k-factor", "1.5"], "between 0 and 1"),
    ] {
        let (code, _, stderr) = common::torse(&args);
        assert_eq!(code, 2, "{args:?}: {stderr}");
        assert!(stderr.contains(want), "{args:?}: {stderr}");
        assert!(!out.exists(), "{args:?}: an output folder was made");
    }
    // -o naming a file: said before reading, and the file is untouched
    let afile = dir.path().join("afile");
    std::fs::write(&afile, b"keep").unwrap();
    let (code, _, stderr) = common::torse(&["fit", &broken, "-o", afile.to_str().unwrap()]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("afile") && stderr.contains("not a folder"), "{stderr}");
    assert_eq!(std::fs::read(&afile).unwrap(), b"keep");
}

#[test]
fn inputs_that_are_no_model_file_are_named_as_such() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = out.to_str().unwrap();
    let folder = dir.path().join("models.step");
    std::fs::create_dir(&folder).unwrap();
    let missing = dir.path().join("missing.obj");
    let noext = dir.path().join("README");
    std::fs::write(&noext, b"just some words\n").unwrap();
    for (input, want) in [(&folder, "is a folder"), (&missing, "no such file"), (&noext, "no file extension")] {
        for cmd in [vec!["fit", input.to_str().unwrap(), "-o", o], vec!["inspect", input.to_str().unwrap()]] {
            let (code, _, stderr) = common::torse(&cmd);
            assert_eq!(code, 2, "{cmd:?}: {stderr}");
            assert!(stderr.contains(input.file_name().unwrap().to_str().unwrap()) && stderr.contains(want), "{cmd:?}: {stderr}");
            assert!(!stderr.contains("unknown file type '.'"), "{stderr}");
        }
    }
}

#[test]
fn the_content_decides_the_format_and_a_wrong_name_is_noted() {
    // a STEP file named .obj, an OBJ named .step, a file with no extension
    let dir = tempfile::tempdir().unwrap();
    let step_as_obj = dir.path().join("cylinder.obj");
    std::fs::copy(fixture("step/occt-cylinder.step"), &step_as_obj).unwrap();
    let obj_as_step = dir.path().join("cone.step");
    std::fs::copy(fixture("made/cylinder.obj"), &obj_as_step).unwrap();
    let bare = dir.path().join("cylinder");
    std::fs::copy(fixture("step/occt-cylinder.step"), &bare).unwrap();
    for (p, parts, note) in [(&step_as_obj, 3, true), (&obj_as_step, 1, true), (&bare, 3, false)] {
        let (code, stdout, stderr) = common::torse(&["inspect", p.to_str().unwrap(), "--json"]);
        assert_eq!(code, 0, "{p:?}: {stderr}");
        let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
        // a mesh part counts as one, a CAD solid as its faces
        let n: usize = v["parts"].as_array().unwrap().iter().map(|p| p["faces"].as_array().map_or(1, Vec::len)).sum();
        assert_eq!(n, parts, "{p:?}: {v}");
        let noted = v["notes"].as_array().unwrap().iter().any(|n| n.as_str().unwrap().contains("is named as"));
        assert_eq!(noted, note, "{p:?}: {}", v["notes"]);
    }
}

#[test]
fn outputs_writes_only_the_files_asked_for() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let cyl = fixture("made/cylinder.obj");
    let (code, _, stderr) = common::torse(&["fit", &cyl, "-o", out.to_str().unwrap(), "--outputs", "dxf,svg"]);
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(common::files_in(&out), vec!["development.dxf", "development.svg", "report.json"]);
    let r = common::report_of(&out);
    let listed: Vec<String> =
        r["files"].as_array().unwrap().iter().map(|f| std::path::Path::new(f.as_str().unwrap()).file_name().unwrap().to_string_lossy().into_owned()).collect();
    assert_eq!(listed, vec!["development.dxf", "development.svg", "report.json"]);
    // the pattern is the one a full run writes
    let full = dir.path().join("full");
    let (code, _, stderr) = common::torse(&["fit", &cyl, "-o", full.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(std::fs::read(out.join("development.svg")).unwrap(), std::fs::read(full.join("development.svg")).unwrap());
    assert_eq!(common::report_of(&full)["area_flat"], r["area_flat"]);
    // an unknown name is a usage error
    let (code, _, stderr) = common::torse(&["fit", &cyl, "-o", out.to_str().unwrap(), "--outputs", "dxf,pdf"]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("unknown output 'pdf'"), "{stderr}");
}

#[test]
fn progress_is_drawn_on_a_terminal_only() {
    // under a pseudo-terminal (script(1)) the run draws its stage line on stderr;
    // piped, as here, nothing but the results
    let dir = tempfile::tempdir().unwrap();
    let cyl = fixture("made/cylinder.obj");
    let bin = env!("CARGO_BIN_EXE_torse");
    let piped = std::process::Command::new(bin).args(["fit", &cyl, "-o", dir.path().join("a").to_str().unwrap()]).output().unwrap();
    assert!(piped.status.success());
    let err = String::from_utf8_lossy(&piped.stderr);
    assert!(!err.contains("torse fit cylinder.obj:"), "progress drawn into a pipe: {err}");
    let script = std::path::Path::new("/usr/bin/script");
    assert!(script.exists(), "script(1) (util-linux) is needed to run torse under a pseudo-terminal");
    for (quiet, drawn) in [(false, true), (true, false)] {
        let out = dir.path().join(if quiet { "q" } else { "b" });
        let cmd = format!("{bin} fit {cyl} -o {}{}", out.display(), if quiet { " --quiet" } else { "" });
        let tty = std::process::Command::new(script).args(["-qec", &cmd, "/dev/null"]).output().unwrap();
        assert!(tty.status.success(), "{}", String::from_utf8_lossy(&tty.stderr));
        let all = String::from_utf8_lossy(&tty.stdout);
        assert_eq!(all.contains("torse fit cylinder.obj:"), drawn, "quiet {quiet}: {all}");
        assert!(all.contains("max deviation"), "{all}");
    }
    // the other long commands too: sheet metal and inspect
    let part = fixture("step/occ_zigzag.step");
    for (args, title) in [
        (format!("{bin} fit {part} -o {} --sheet-metal", dir.path().join("s").display()), "torse fit --sheet-metal occ_zigzag.step:"),
        (format!("{bin} inspect {part}"), "torse inspect occ_zigzag.step:"),
    ] {
        let tty = std::process::Command::new(script).args(["-qec", &args, "/dev/null"]).output().unwrap();
        assert!(tty.status.success(), "{}", String::from_utf8_lossy(&tty.stderr));
        let all = String::from_utf8_lossy(&tty.stdout);
        assert!(all.contains(title), "{title} not drawn: {all}");
        let piped = std::process::Command::new("sh").args(["-c", &args]).output().unwrap();
        assert!(!String::from_utf8_lossy(&piped.stderr).contains(title), "progress drawn into a pipe");
    }
}
