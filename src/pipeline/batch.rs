//! `torse fit A.step B.obj … -o DIR` and `torse fit FOLDER -o DIR`: many inputs, each
//! fitted by its own child process of the same binary into `DIR/<name>/`, several at
//! a time, with a summary table (`DIR/summary.json`, `DIR/summary.csv`) at the end.
//!
//! One process per file is the unit: a crash, an abort or an out-of-memory kill of
//! one fit cannot take the others down, each file's memory is returned when its
//! process ends, and the same unit scales out under a job runner (GNU parallel, a
//! Slurm array) when one machine is not enough.
//!
//! Output folder names: the input's file stem (`part.step` → `part/`); when several
//! inputs share a stem, each of them gets its whole file name (`part.step/`,
//! `part.obj/`); a name still taken (the same file name in two folders, or
//! `summary.json`/`summary.csv`) gets `-2`, `-3`, … in input order.
//!
//! Exit code of the batch: 0 when every child exited 0, else the largest of the
//! children's codes (1 refused, 2 bad input or I/O, 3 partial; a child killed by a
//! signal counts as 128 + the signal number, as a shell reports it).
use crate::error::{Error, Result, EXIT_BAD_INPUT, EXIT_PARTIAL, EXIT_REFUSED};
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::time::{Instant, SystemTime};

/// The file extensions a folder input contributes (case-insensitive).
pub const INPUT_EXTENSIONS: [&str; 5] = ["step", "stp", "obj", "gltf", "glb"];

/// The inputs of a batch: files as given, and for each folder every file in it (not
/// in subfolders) with one of [`INPUT_EXTENSIONS`], sorted by name.
///
/// # Errors
/// [`Error::Input`] naming a folder that cannot be read or holds no input file.
pub fn expand_inputs(inputs: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for p in inputs {
        if !p.is_dir() {
            // a missing or unreadable file is the child's to report, in its row
            out.push(p.clone());
            continue;
        }
        let err = |reason: String| Error::Input { path: p.clone(), reason };
        let mut found: Vec<PathBuf> = std::fs::read_dir(p)
            .map_err(|e| err(format!("cannot read the folder: {e}")))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|f| f.is_file() && f.extension().is_some_and(|x| INPUT_EXTENSIONS.iter().any(|k| x.eq_ignore_ascii_case(k))))
            .collect();
        if found.is_empty() {
            return Err(err(format!("is a folder with no input file in it (.{})", INPUT_EXTENSIONS.join(", ."))));
        }
        found.sort();
        out.extend(found);
    }
    Ok(out)
}

/// The output folder name of each input (see the module documentation for the rule).
pub fn output_names(inputs: &[PathBuf]) -> Vec<String> {
    let name = |p: &PathBuf| p.file_name().map_or_else(|| "input".to_string(), |n| n.to_string_lossy().into_owned());
    let stem = |p: &PathBuf| p.file_stem().map_or_else(|| name(p), |n| n.to_string_lossy().into_owned());
    let stems: Vec<String> = inputs.iter().map(stem).collect();
    let mut taken: std::collections::HashSet<String> = ["summary.json", "summary.csv"].iter().map(|s| s.to_string()).collect();
    let mut out = Vec::with_capacity(inputs.len());
    for (i, p) in inputs.iter().enumerate() {
        let shared = stems.iter().filter(|s| **s == stems[i]).count() > 1;
        let base = if shared { name(p) } else { stems[i].clone() };
        let mut candidate = base.clone();
        let mut k = 2;
        while taken.contains(&candidate) {
            candidate = format!("{base}-{k}");
            k += 1;
        }
        taken.insert(candidate.clone());
        out.push(candidate);
    }
    out
}

/// The options of a `torse fit` call for its children: `args` (what follows `fit`
/// on the command line) without the positional inputs and without the options named
/// in `dropped` (each given as `--long` or `-s`, with their values). `takes_value`
/// tells whether an option (`--long` or `-s`) takes a value, so that a value is
/// never read as an input. Short flags given together (`-qj2`) come back one by one.
pub fn child_args(args: &[OsString], takes_value: &dyn Fn(&str) -> bool, dropped: &[&str]) -> Vec<OsString> {
    let mut out = Vec::new();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let s = a.to_string_lossy();
        if s == "--" {
            break; // everything after is positional: inputs
        }
        if let Some(long) = s.strip_prefix("--") {
            let (name, inline) = match long.split_once('=') {
                Some((n, _)) => (format!("--{n}"), true),
                None => (format!("--{long}"), false),
            };
            let value = if !inline && takes_value(&name) { it.next() } else { None };
            if !dropped.contains(&name.as_str()) {
                out.push(a.clone());
                out.extend(value.cloned());
            }
        } else if s.len() > 1 && s.starts_with('-') {
            let chars: Vec<char> = s[1..].chars().collect();
            for (k, c) in chars.iter().enumerate() {
                let flag = format!("-{c}");
                if takes_value(&flag) {
                    let rest: String = chars[k + 1..].iter().collect();
                    let value = if rest.is_empty() { it.next().cloned() } else { Some(OsString::from(rest)) };
                    if !dropped.contains(&flag.as_str()) {
                        out.push(OsString::from(flag));
                        out.extend(value);
                    }
                    break;
                }
                if !dropped.contains(&flag.as_str()) {
                    out.push(OsString::from(flag));
                }
            }
        }
        // anything else is an input
    }
    out
}

/// How a batch runs its children.
#[derive(Clone, Debug)]
pub struct BatchOptions {
    /// the `torse` binary to run (normally `std::env::current_exe()`)
    pub exe: PathBuf,
    /// options passed to every child after `fit INPUT -o DIR/<name>` (see
    /// [`child_args`]); `--quiet` is added
    pub args: Vec<OsString>,
    /// children running at the same time (at least 1)
    pub jobs: usize,
}

/// The default of `--jobs`: the number of cores, at least 1.
pub fn default_jobs() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get()).max(1)
}

/// One input's line of the summary table.
#[derive(Clone, Debug, serde::Serialize)]
pub struct BatchRow {
    /// the input as given (or as found in a folder)
    pub path: PathBuf,
    /// its output folder
    pub output: PathBuf,
    /// the child's exit code (128 + signal for a child killed by a signal)
    pub exit_code: i32,
    /// "ok", "over tolerance", "refused", "partial", "bad input" or "error"
    pub status: String,
    /// fitted segments (report.json)
    pub segments: Option<usize>,
    /// largest deviation, model units (report.json)
    pub max_deviation: Option<f64>,
    /// tolerance used, model units (report.json)
    pub tolerance: Option<f64>,
    /// model units (report.json)
    pub units: Option<String>,
    /// area of the output surface (report.json)
    pub area_3d: Option<f64>,
    /// area of the flat pattern (report.json)
    pub area_flat: Option<f64>,
    /// wall-clock seconds of the child
    pub seconds: f64,
    /// on failure, the first error line of the child's stderr (else empty)
    pub message: String,
}

impl BatchRow {
    /// The line printed as the input finishes: `[k/n] PATH: status, …`.
    pub fn line(&self, k: usize, n: usize) -> String {
        let mut s = format!("[{k}/{n}] {}: {}", self.path.display(), self.status);
        if let (Some(seg), Some(d)) = (self.segments, self.max_deviation) {
            s += &format!(", {seg} segment(s), max deviation {d:.3e} {}", self.units.as_deref().unwrap_or(""));
        }
        if !self.message.is_empty() {
            s += &format!(" ({})", self.message);
        }
        s + &format!(", {:.1} s → {}", self.seconds, self.output.display())
    }
}

/// What a batch did: one row per input, in input order.
#[derive(Clone, Debug, serde::Serialize)]
pub struct BatchSummary {
    /// the output folder
    pub output: PathBuf,
    /// children run at the same time
    pub jobs: usize,
    /// the batch's exit code (see the module documentation)
    pub exit_code: i32,
    /// number of inputs by status
    pub counts: std::collections::BTreeMap<String, usize>,
    /// the rows
    pub files: Vec<BatchRow>,
}

/// The status of a child from its exit code and its report's `status`.
fn status_of(code: i32, report: Option<&serde_json::Value>) -> String {
    match code {
        0 => match report.and_then(|r| r["status"].as_str()) {
            Some("over tolerance") => "over tolerance".into(),
            _ => "ok".into(),
        },
        EXIT_REFUSED => "refused".into(),
        EXIT_BAD_INPUT => "bad input".into(),
        EXIT_PARTIAL => "partial".into(),
        _ => "error".into(),
    }
}

/// The first line of stderr that says `error:`, else the first non-empty one.
fn first_error_line(stderr: &[u8]) -> String {
    let text = String::from_utf8_lossy(stderr);
    let mut lines = text.lines().map(str::trim).filter(|l| !l.is_empty());
    let first = lines.clone().next().unwrap_or("");
    lines.find(|l| l.contains("error:")).unwrap_or(first).to_string()
}

/// Runs one child: `exe fit INPUT -o OUT ARGS --quiet`.
fn run_one(input: &Path, out: &Path, opts: &BatchOptions, threads: Option<usize>) -> BatchRow {
    let start = Instant::now();
    let started = SystemTime::now();
    let mut cmd = std::process::Command::new(&opts.exe);
    cmd.arg("fit").arg(input).arg("-o").arg(out).args(&opts.args).arg("--quiet");
    cmd.stdin(std::process::Stdio::null()).stdout(std::process::Stdio::null()).stderr(std::process::Stdio::piped());
    if let Some(t) = threads {
        cmd.env("RAYON_NUM_THREADS", t.to_string());
    }
    let (code, message) = match cmd.output() {
        Ok(o) => {
            let code = exit_code_of(&o.status);
            (code, if code == 0 { String::new() } else { first_error_line(&o.stderr) })
        }
        Err(e) => (EXIT_BAD_INPUT, format!("cannot start {}: {e}", opts.exe.display())),
    };
    let seconds = start.elapsed().as_secs_f64();
    // the report this child wrote (not one left from an earlier run)
    let report_path = out.join("report.json");
    // (2 s of slack for file systems with coarse modification times)
    let since = started.checked_sub(std::time::Duration::from_secs(2)).unwrap_or(SystemTime::UNIX_EPOCH);
    let fresh = std::fs::metadata(&report_path).and_then(|m| m.modified()).is_ok_and(|t| t >= since);
    let report: Option<serde_json::Value> =
        if fresh && code != EXIT_BAD_INPUT { std::fs::read(&report_path).ok().and_then(|b| serde_json::from_slice(&b).ok()) } else { None };
    let r = report.as_ref();
    let num = |k: &str| r.and_then(|r| r[k].as_f64());
    BatchRow {
        path: input.to_path_buf(),
        output: out.to_path_buf(),
        exit_code: code,
        status: status_of(code, r),
        segments: r.and_then(|r| r["segments"].as_array().map(Vec::len)),
        max_deviation: num("max_deviation"),
        tolerance: num("tolerance"),
        units: r.and_then(|r| r["units"].as_str().map(str::to_string)),
        area_3d: num("area_3d"),
        area_flat: num("area_flat"),
        seconds,
        message,
    }
}

#[cfg(unix)]
fn exit_code_of(s: &std::process::ExitStatus) -> i32 {
    use std::os::unix::process::ExitStatusExt;
    s.code().or_else(|| s.signal().map(|n| 128 + n)).unwrap_or(EXIT_BAD_INPUT)
}

#[cfg(not(unix))]
fn exit_code_of(s: &std::process::ExitStatus) -> i32 {
    s.code().unwrap_or(EXIT_BAD_INPUT)
}

/// Fits every input in its own child process into `output/<name>/`, `opts.jobs` at a
/// time; calls `on_done(k, n, row)` as the k-th of n finishes; writes
/// `output/summary.json` and `output/summary.csv` (atomically) with the rows in
/// input order.
///
/// # Errors
/// [`Error::Output`] naming the output folder when it cannot be made (or is a file)
/// or a summary file cannot be written. A failing input is a row, not an error.
pub fn run_batch(inputs: &[PathBuf], output: &Path, opts: &BatchOptions, on_done: &mut dyn FnMut(usize, usize, &BatchRow)) -> Result<BatchSummary> {
    let out_err = |reason: String| Error::Output { path: output.to_path_buf(), reason };
    if output.exists() && !output.is_dir() {
        return Err(out_err("exists and is not a folder".into()));
    }
    std::fs::create_dir_all(output).map_err(|e| out_err(format!("cannot create the output folder: {e}")))?;
    let names = output_names(inputs);
    let n = inputs.len();
    let jobs = opts.jobs.max(1).min(n.max(1));
    // each child's thread pool gets its share of the cores, so that `jobs` children
    // do not run jobs × cores threads (results do not depend on the thread count);
    // a RAYON_NUM_THREADS the user set is inherited as it is
    let threads = if std::env::var_os("RAYON_NUM_THREADS").is_some() { None } else { Some((default_jobs() / jobs).max(1)) };
    let next = std::sync::atomic::AtomicUsize::new(0);
    let mut rows: Vec<Option<BatchRow>> = vec![None; n];
    let (tx, rx) = std::sync::mpsc::channel::<(usize, BatchRow)>();
    std::thread::scope(|s| {
        for _ in 0..jobs {
            let tx = tx.clone();
            let (next, names) = (&next, &names);
            s.spawn(move || loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                if i >= n {
                    break;
                }
                let row = run_one(&inputs[i], &output.join(&names[i]), opts, threads);
                if tx.send((i, row)).is_err() {
                    break;
                }
            });
        }
        drop(tx);
        for (k, (i, row)) in rx.into_iter().enumerate() {
            on_done(k + 1, n, &row);
            rows[i] = Some(row);
        }
    });
    let files: Vec<BatchRow> = rows.into_iter().flatten().collect();
    let mut counts = std::collections::BTreeMap::new();
    for r in &files {
        *counts.entry(r.status.clone()).or_insert(0) += 1;
    }
    let exit_code = files.iter().map(|r| r.exit_code).max().unwrap_or(0).max(0);
    let summary = BatchSummary { output: output.to_path_buf(), jobs, exit_code, counts, files };
    let json = serde_json::to_vec_pretty(&summary).map_err(|e| out_err(format!("cannot serialise the summary: {e}")))?;
    crate::io::atomic::write_atomic(&output.join("summary.json"), &json)?;
    crate::io::atomic::write_atomic(&output.join("summary.csv"), summary_csv(&summary.files).as_bytes())?;
    Ok(summary)
}

/// The CSV columns, in order.
pub const CSV_COLUMNS: [&str; 12] =
    ["path", "output", "exit_code", "status", "segments", "max_deviation", "tolerance", "units", "area_3d", "area_flat", "seconds", "message"];

/// The rows as CSV (RFC 4180: fields with a comma, quote or line break quoted; an
/// absent value is empty).
pub fn summary_csv(rows: &[BatchRow]) -> String {
    fn field(s: &str) -> String {
        if s.contains([',', '"', '\n', '\r']) {
            format!("\"{}\"", s.replace('"', "\"\""))
        } else {
            s.to_string()
        }
    }
    // shortest round-trip form with an exponent where it is shorter (2.2e-13, not 0.00000000000022)
    let num = |x: Option<f64>| x.filter(|v| v.is_finite()).and_then(|v| serde_json::to_string(&v).ok()).unwrap_or_default();
    let mut out = CSV_COLUMNS.join(",") + "\n";
    for r in rows {
        let cells = [
            field(&r.path.to_string_lossy()),
            field(&r.output.to_string_lossy()),
            r.exit_code.to_string(),
            field(&r.status),
            r.segments.map_or(String::new(), |s| s.to_string()),
            num(r.max_deviation),
            num(r.tolerance),
            field(r.units.as_deref().unwrap_or("")),
            num(r.area_3d),
            num(r.area_flat),
            format!("{:.3}", r.seconds),
            field(&r.message),
        ];
        out += &cells.join(",");
        out += "\n";
    }
    out
}

/// True when a `torse fit` call is a batch: several inputs, or one folder.
pub fn is_batch(first: &Path, more: &[PathBuf]) -> bool {
    !more.is_empty() || first.is_dir()
}

/// The arguments after the subcommand in `argv` (program name first): global flags
/// before the subcommand take no value, so the first token not starting with `-`
/// after the program name is the subcommand.
pub fn after_subcommand(argv: &[OsString]) -> &[OsString] {
    let at = argv.iter().skip(1).position(|a| !a.to_string_lossy().starts_with('-')).map_or(argv.len(), |p| p + 2);
    argv.get(at..).unwrap_or(&[])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(a: &[&str]) -> Vec<OsString> {
        a.iter().map(OsString::from).collect()
    }

    #[test]
    fn child_args_keep_the_options_and_drop_inputs_output_and_jobs() {
        let takes = |f: &str| matches!(f, "-o" | "--output" | "-j" | "--jobs" | "--tolerance" | "--outputs");
        let drop = ["-o", "--output", "-j", "--jobs", "-q", "--quiet"];
        let a = v(&["a.step", "--tolerance", "-1", "b.obj", "-o", "out", "--jobs=3", "--partial", "-qj2", "--outputs=dxf", "c.glb", "--", "-d.obj"]);
        assert_eq!(child_args(&a, &takes, &drop), v(&["--tolerance", "-1", "--partial", "--outputs=dxf"]));
        let a = v(&["-oout", "x.step", "--output", "o2", "-j", "4"]);
        assert!(child_args(&a, &takes, &drop).is_empty());
        assert_eq!(after_subcommand(&v(&["torse", "-q", "fit", "a", "b"])), v(&["a", "b"]).as_slice());
    }

    #[test]
    fn equal_stems_take_their_file_names_and_equal_names_a_number() {
        let p = |a: &[&str]| a.iter().map(PathBuf::from).collect::<Vec<_>>();
        assert_eq!(output_names(&p(&["a/part.step", "b.obj", "part.obj"])), vec!["part.step", "b", "part.obj"]);
        assert_eq!(output_names(&p(&["x/part.step", "y/part.step", "z.step"])), vec!["part.step", "part.step-2", "z"]);
        assert_eq!(output_names(&p(&["summary.json.obj"])), vec!["summary.json-2"]);
    }

    #[test]
    fn status_by_exit_code_and_report() {
        let over = serde_json::json!({"status": "over tolerance"});
        assert_eq!(status_of(0, None), "ok");
        assert_eq!(status_of(0, Some(&over)), "over tolerance");
        assert_eq!((status_of(1, None), status_of(2, None), status_of(3, None)), ("refused".into(), "bad input".into(), "partial".into()));
        // a panic (101) or a kill by a signal (128 + 9)
        assert_eq!((status_of(101, None), status_of(137, None)), ("error".into(), "error".into()));
        assert_eq!(first_error_line(b"torse: hint: x\ntorse: error: a.step: bad\nmore"), "torse: error: a.step: bad");
        assert_eq!(first_error_line(b"\n  killed\n"), "killed");
    }

    #[test]
    fn csv_quotes_commas_and_quotes() {
        let row = BatchRow {
            path: "a,b.step".into(),
            output: "out/a,b".into(),
            exit_code: 2,
            status: "bad input".into(),
            segments: None,
            max_deviation: None,
            tolerance: Some(0.5),
            units: None,
            area_3d: Some(f64::NAN),
            area_flat: None,
            seconds: 0.25,
            message: "torse: error: \"x\"".into(),
        };
        let csv = summary_csv(&[row]);
        assert_eq!(csv.lines().nth(1), Some("\"a,b.step\",\"out/a,b\",2,bad input,,,0.5,,,,0.250,\"torse: error: \"\"x\"\"\""));
    }
}
