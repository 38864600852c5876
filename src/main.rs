//! The `torse` command line: parses arguments and calls the library.
/// A line on stdout; a closed pipe (`torse inspect … | head`) is not an error.
macro_rules! outln {
    ($($a:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($a)*);
    }};
}

/// Text on stdout, as [`outln`] without the newline.
macro_rules! out {
    ($($a:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stdout(), $($a)*);
    }};
}

use anyhow::Result;
use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};
use torse::io::limits::ImportLimits;
use torse::io::step_in::{StepLimits, StepReadOptions};

#[derive(Parser)]
#[command(name = "torse", version, about = "Developable surfaces for manufacturing: fit, convert, unfold")]
struct Cli {
    /// no progress line on the terminal (stderr); results and warnings still print
    #[arg(short, long, global = true)]
    quiet: bool,
    /// say more: `fit` prints the run's notes and the time of each stage (stderr);
    /// `inspect` lists every face
    #[arg(short, long, global = true, conflicts_with = "quiet")]
    verbose: bool,
    #[command(subcommand)]
    command: Command,
}

/// Caps on what an input may make torse read or allocate (README, "Limits").
/// Unset flags keep the defaults of [`ImportLimits`] and [`StepLimits`].
#[derive(clap::Args, Clone, Copy, Debug, Default)]
struct LimitArgs {
    /// largest input file, and largest external glTF buffer, in bytes [default: 2 GiB mesh, 1 GiB STEP]
    #[arg(long, value_name = "BYTES")]
    max_input_bytes: Option<u64>,
    /// largest number of vertices an OBJ or glTF mesh may have [default: 50000000]
    #[arg(long, value_name = "N")]
    max_vertices: Option<usize>,
    /// largest number of triangles an OBJ or glTF mesh may have [default: 100000000]
    #[arg(long, value_name = "N")]
    max_triangles: Option<usize>,
    /// largest number of entity instances in a STEP file (also bounds its faces and part occurrences) [default: 20000000]
    #[arg(long, value_name = "N")]
    max_step_entities: Option<usize>,
    /// largest number of surface samples taken over all faces of a STEP model [default: 100000000]
    #[arg(long, value_name = "N")]
    max_step_samples: Option<usize>,
    /// deepest glTF node hierarchy and deepest STEP parameter nesting [default: 64 glTF, 32 STEP]
    #[arg(long, value_name = "LEVELS")]
    max_nesting: Option<usize>,
    /// longest chain of STEP references followed (curve of a curve, offset of an offset, assembly levels) [default: 64]
    #[arg(long, value_name = "LEVELS")]
    max_reference_depth: Option<usize>,
}

impl LimitArgs {
    /// The mesh and STEP reader limits with the flags applied.
    fn limits(&self) -> (ImportLimits, StepReadOptions) {
        let d = ImportLimits::default();
        let mesh = ImportLimits {
            max_file_bytes: self.max_input_bytes.unwrap_or(d.max_file_bytes),
            max_vertices: self.max_vertices.unwrap_or(d.max_vertices),
            max_triangles: self.max_triangles.unwrap_or(d.max_triangles),
            max_nesting: self.max_nesting.unwrap_or(d.max_nesting),
        };
        let s = StepLimits::default();
        let step = StepReadOptions {
            limits: StepLimits {
                max_file_bytes: self.max_input_bytes.unwrap_or(s.max_file_bytes),
                max_entities: self.max_step_entities.unwrap_or(s.max_entities),
                max_nesting: self.max_nesting.unwrap_or(s.max_nesting),
                max_reference_depth: self.max_reference_depth.unwrap_or(s.max_reference_depth),
                max_samples: self.max_step_samples.unwrap_or(s.max_samples),
            },
            ..StepReadOptions::default()
        };
        (mesh, step)
    }
}

#[derive(Subcommand)]
enum Command {
    /// Build the built-in conical duct piece, convert it exactly, and write its files.
    Demo {
        /// output folder
        #[arg(short, long, default_value = "torse-demo")]
        output: PathBuf,
    },
    /// Fit developable patches to a mesh or CAD file and write surface, development and report.
    Fit {
        /// input file (.obj, .gltf, .glb, .step, .stp), or a folder of them
        input: PathBuf,
        /// more input files or folders: each input is then fitted by its own process
        /// into OUTPUT/<name>/, with OUTPUT/summary.json and summary.csv (README, "Many files")
        #[arg(value_name = "MORE")]
        more_inputs: Vec<PathBuf>,
        /// inputs fitted side by side with several inputs or a folder [default: number of cores]
        #[arg(short, long, value_name = "N")]
        jobs: Option<usize>,
        /// output folder
        #[arg(short, long)]
        output: PathBuf,
        /// spline degree
        #[arg(long, default_value_t = 3)]
        degree: usize,
        /// largest allowed point-to-surface distance, in model units (default 2e-4 of the bounding-box diagonal)
        #[arg(long)]
        tolerance: Option<f64>,
        /// allow the curve of regression (cuspidal edge) inside the exported part; by
        /// default each fit keeps it out of the region the data cover (paper §4.4)
        #[arg(long)]
        allow_cuspidal_edge: bool,
        /// wavelet level of detail: each fitted segment truncated to 2^N knot spans
        /// (the deviation reported is the truncation's)
        #[arg(long)]
        lod: Option<usize>,
        /// treat each STEP solid as a sheet-metal part of constant thickness: develop
        /// its neutral surface (bend allowances by the K-factor) instead of fitting faces
        #[arg(long)]
        sheet_metal: bool,
        /// K-factor of the neutral fibre (fraction of the thickness from the inner
        /// skin of each bend), with --sheet-metal
        #[arg(long, default_value_t = torse::sheet::DEFAULT_K_FACTOR, requires = "sheet_metal")]
        k_factor: f64,
        /// when some pieces are not developable within the tolerance, write the pieces
        /// that fitted and list the refused ones in report.json (exit code 3)
        #[arg(long, conflicts_with = "sheet_metal")]
        partial: bool,
        /// the files to write besides report.json, comma-separated: step, glb, obj,
        /// dxf, svg, html (e.g. `--outputs dxf,svg` for the pattern alone) [default: all]
        #[arg(long, value_parser = torse::pipeline::run::Outputs::parse)]
        outputs: Option<torse::pipeline::run::Outputs>,
        /// the length unit of an input that has none (OBJ; glTF, which assumes metres):
        /// mm, cm, m, in or ft
        #[arg(long, value_parser = unit_arg)]
        units: Option<torse::mesh::LengthUnit>,
        /// the length unit of the results: mm, cm, m, in or ft (default: the input's);
        /// the model is converted as it is read
        #[arg(long, value_parser = unit_arg)]
        output_units: Option<torse::mesh::LengthUnit>,
        /// nest the development's pieces on stock sheets of WIDTHxHEIGHT model units
        /// (e.g. 1000x2000), filled in order; by default one roughly square layout
        #[arg(long, value_name = "WxH", value_parser = torse::nest::parse_sheet_size)]
        sheet: Option<[f64; 2]>,
        #[command(flatten)]
        limits: LimitArgs,
    },
    /// Show what a file holds and how developable each part is.
    Inspect {
        /// input file
        input: PathBuf,
        /// print JSON instead of text (per part: faces with type, radii, axes, areas)
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        limits: LimitArgs,
    },
    /// Approximate the surface between the two boundary contours of an open tube-like mesh
    /// by a cone spline; write exact STEP, development, plots and report.
    Cones {
        /// input mesh (.obj, .gltf, .glb, .step, .stp) with two boundary loops in parallel planes
        input: PathBuf,
        /// output folder
        #[arg(short, long)]
        output: PathBuf,
        /// level j of the cone spline (2^j cones)
        #[arg(long, default_value_t = 4)]
        level: usize,
        /// deviation form: 15 (sum of squares) or 16 (integrated over the height)
        #[arg(long, default_value_t = 16, value_parser = clap::value_parser!(u8).range(15..=16))]
        form: u8,
        #[command(flatten)]
        limits: LimitArgs,
    },
    /// Convert a tessellation: OBJ / glTF / GLB / STEP in, .obj or .glb out.
    Convert {
        /// input file
        input: PathBuf,
        /// output file (.obj or .glb)
        output: PathBuf,
        #[command(flatten)]
        limits: LimitArgs,
    },
}

/// Keeps freed memory for reuse instead of handing it back to the kernel: a run
/// allocates and frees arrays of tens of MB stage after stage, and each fresh
/// mapping costs a page fault per 4 KiB page (~0.15 s of 3.7 s on a 10⁶-vertex
/// fit). glibc serves blocks up to `M_MMAP_THRESHOLD` (32 MiB, its maximum) from
/// its heaps and trims them only above `M_TRIM_THRESHOLD`. Two heaps, one a core
/// (`M_ARENA_MAX`): with a heap per worker each kept its own freed blocks, the peak
/// ~90 MB above the live data (10⁶ vertices: 771 → 600 MiB with the round's other
/// savings); with one, the threads queued for it (featuretype.STEP: 2.8 → 3.3 s).
fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets allocator parameters; called before any thread starts
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, i32::MAX);
        libc::mallopt(libc::M_ARENA_MAX, 2);
    }
}

/// One worker thread more than the machine has cores (unless `RAYON_NUM_THREADS`
/// says otherwise): the writers block in `write`/`fsync` and every stage faults in
/// fresh pages, and a spare worker keeps the cores busy meanwhile (10⁶ vertices:
/// 3.05 → 2.98 s mean of 4 runs; results do not depend on the thread count).
fn spare_worker() {
    if std::env::var_os("RAYON_NUM_THREADS").is_some() {
        return;
    }
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    // an error means a pool exists already: nothing to do
    let _ = rayon::ThreadPoolBuilder::new().num_threads(cores + 1).build_global();
}

/// Exit code of a run stopped by Ctrl-C (SIGINT) or SIGTERM: the shell's 128 + 2.
const EXIT_INTERRUPTED: i32 = 130;

/// On Ctrl-C or SIGTERM: every temporary output is removed (a set being swapped in
/// is finished first), so each output folder holds its earlier complete set or the
/// new one, never a mix ([`torse::io::atomic::interrupt`]).
fn stop_cleanly_on_interrupt() {
    let handler = || {
        torse::io::atomic::interrupt();
        eprintln!("\ntorse: interrupted: no output was changed that was not complete");
        std::process::exit(EXIT_INTERRUPTED);
    };
    // (fails only if a handler exists already)
    let _ = ctrlc::set_handler(handler);
}

fn main() {
    keep_freed_memory();
    spare_worker();
    stop_cleanly_on_interrupt();
    let cli = Cli::parse();
    let input = cli.command.input().map(Path::to_path_buf);
    if let Err(e) = run(cli) {
        let msg = format!("{e:#}");
        // every message names the input: the readers do, later stages may not
        match input {
            Some(p) if !msg.contains(&p.display().to_string()) => eprintln!("torse: error: {}: {msg}", p.display()),
            _ => eprintln!("torse: error: {msg}"),
        }
        // 1 refused, 2 bad input or I/O (clap's usage errors are 2 as well)
        let code = match e.downcast_ref::<torse::Error>() {
            Some(t) => t.exit_code(),
            None if e.downcast_ref::<std::io::Error>().is_some() => torse::error::EXIT_BAD_INPUT,
            None => torse::error::EXIT_REFUSED,
        };
        std::process::exit(code);
    }
}

impl Command {
    /// The input file of the commands that read one.
    fn input(&self) -> Option<&Path> {
        match self {
            Command::Demo { .. } => None,
            Command::Fit { input, .. } | Command::Inspect { input, .. } | Command::Cones { input, .. } | Command::Convert { input, .. } => Some(input),
        }
    }
}

/// A length as messages give it: 4 significant digits and the unit ("0.2747 mm").
fn len(x: f64, unit: &str) -> String {
    torse::figures::length(x, unit)
}

/// A length unit as `--units` and `--output-units` take it.
fn unit_arg(name: &str) -> std::result::Result<torse::mesh::LengthUnit, String> {
    torse::mesh::LengthUnit::parse(name)
        .filter(|u| *u != torse::mesh::LengthUnit::Unitless)
        .ok_or_else(|| format!("'{name}' is not a length unit: use mm, cm, m, in or ft"))
}

/// `torse fit` with several inputs or a folder: each input fitted by a child process
/// of this binary with the same options (README, "Many files"); prints a line per
/// input as it finishes and returns the batch's exit code.
fn fit_batch(inputs: &[PathBuf], output: &Path, jobs: Option<usize>, quiet: bool) -> i32 {
    use clap::CommandFactory as _;
    use torse::pipeline::batch;
    let fail = |e: torse::Error| {
        eprintln!("torse: error: {e}");
        e.exit_code()
    };
    let inputs = match batch::expand_inputs(inputs) {
        Ok(i) => i,
        Err(e) => return fail(e),
    };
    let exe = match std::env::current_exe() {
        Ok(x) => x,
        Err(e) => {
            eprintln!("torse: error: cannot find the torse binary to run for each input: {e}");
            return torse::error::EXIT_BAD_INPUT;
        }
    };
    // the children get this call's options as written: which options take a value
    // comes from the parser itself, so options added later pass through as well
    let mut cli = Cli::command();
    cli.build();
    let takes_value = |flag: &str| {
        cli.find_subcommand("fit").is_some_and(|fit| {
            fit.get_arguments().any(|a| {
                a.get_action().takes_values()
                    && (flag.strip_prefix("--").is_some_and(|l| a.get_long() == Some(l))
                        || flag.strip_prefix('-').and_then(|s| s.chars().next()).is_some_and(|c| flag.len() == 2 && a.get_short() == Some(c)))
            })
        })
    };
    let argv: Vec<std::ffi::OsString> = std::env::args_os().collect();
    let args = batch::child_args(batch::after_subcommand(&argv), &takes_value, &["-o", "--output", "-j", "--jobs", "-q", "--quiet"]);
    let opts = batch::BatchOptions { exe, args, jobs: jobs.unwrap_or_else(batch::default_jobs).max(1) };
    if !quiet {
        eprintln!("torse fit: {} input(s), {} at a time, into {}", inputs.len(), opts.jobs.min(inputs.len()), output.display());
    }
    match batch::run_batch(&inputs, output, &opts, &mut |k, n, row| outln!("{}", row.line(k, n))) {
        Ok(s) => {
            let counts: Vec<String> = s.counts.iter().map(|(k, n)| format!("{n} {k}")).collect();
            outln!(
                "torse fit: {} input(s): {}; wrote {}, {}",
                s.files.len(),
                counts.join(", "),
                output.join("summary.json").display(),
                output.join("summary.csv").display()
            );
            use std::io::Write as _;
            let _ = std::io::stdout().flush();
            s.exit_code
        }
        Err(e) => fail(e),
    }
}

/// Relative length or area error of the development above which `torse fit` warns
/// (an exact development is at rounding, ~1e-12).
const DEVELOPMENT_WARN: f64 = 1e-6;

fn run(cli: Cli) -> Result<()> {
    let quiet = cli.quiet;
    let verbose = cli.verbose;
    match cli.command {
        Command::Demo { output } => {
            let summary = torse::demo::run(&output, !quiet)?;
            out!("{summary}");
            Ok(())
        }
        Command::Fit { input, more_inputs, jobs, output, tolerance, k_factor, .. } if torse::pipeline::batch::is_batch(&input, &more_inputs) => {
            // the call's mistakes before any folder is made or child started
            torse::pipeline::usage::check_tolerance(&input, tolerance)?;
            torse::pipeline::usage::check_k_factor(&input, k_factor)?;
            torse::pipeline::usage::check_output_folder(&output)?;
            let mut inputs = vec![input];
            inputs.extend(more_inputs);
            std::process::exit(fit_batch(&inputs, &output, jobs, quiet));
        }
        Command::Fit { input, output, sheet_metal: true, k_factor, limits, units, output_units, sheet, outputs, .. } => {
            let (_, mut step) = limits.limits();
            step.unit = output_units;
            let opts = torse::pipeline::sheet::SheetRunOptions {
                sheet: torse::sheet::SheetOptions::default().with_k_factor(k_factor),
                step,
                units,
                sheet_size: sheet,
                outputs: outputs.unwrap_or_default(),
                progress: !quiet,
            };
            let r = torse::pipeline::sheet::run_sheet_metal(&input, &output, &opts)?;
            let sm = &r["sheet_metal"];
            outln!(
                "torse fit --sheet-metal: thickness {} {u}, K-factor {}, {} bend(s)",
                sm["thickness"],
                sm["k_factor"],
                sm["bends"].as_array().map_or(0, |b| b.len()),
                u = r["units"].as_str().unwrap_or("")
            );
            for b in sm["bends"].as_array().into_iter().flatten() {
                outln!(
                    "  bend {}: r {} angle {:.6}° neutral length {}",
                    b["faces"][0],
                    b["inner_radius"],
                    b["angle_deg"].as_f64().unwrap_or(f64::NAN),
                    b["neutral_length"]
                );
            }
            for f in r["files"].as_array().into_iter().flatten() {
                outln!("  wrote {}", f.as_str().unwrap_or(""));
            }
            Ok(())
        }
        Command::Fit { input, output, degree, tolerance, allow_cuspidal_edge, lod, partial, outputs, limits, units, output_units, sheet, .. } => {
            let (limits, step) = limits.limits();
            let opts = torse::pipeline::run::PipelineOptions {
                limits,
                step,
                degree,
                tolerance,
                keep_cuspidal_edge_out: !allow_cuspidal_edge,
                lod,
                partial,
                outputs: outputs.unwrap_or_default(),
                progress: !quiet,
                units,
                output_units,
                sheet,
                ..Default::default()
            };
            let r = torse::pipeline::run::run_fit(&input, &output, &opts)?;
            if r.status == "partial" {
                let refused: Vec<&torse::pipeline::run::SegmentReport> = r.segments.iter().filter(|s| s.refusal.is_some()).collect();
                eprintln!(
                    "torse: partial result: {} of {} pieces refused (not developable within {}):",
                    refused.len(),
                    r.segments.len(),
                    len(r.tolerance, &r.units)
                );
                for s in &refused {
                    eprintln!("  {}: deviation {}: {}", s.name, len(s.max_deviation, &r.units), s.refusal.as_deref().unwrap_or(""));
                }
            }
            outln!(
                "torse fit: {} segment(s), max deviation {}, rms {} (tolerance {})",
                r.segments.len(),
                len(r.max_deviation, &r.units),
                len(r.rms_deviation, &r.units),
                len(r.tolerance, &r.units)
            );
            for f in &r.files {
                outln!("  wrote {}", f.display());
            }
            if verbose {
                for n in &r.notes {
                    eprintln!("torse: note: {n}");
                }
                let stages: Vec<String> = r.timings.iter().map(|t| format!("{} {} s", t.stage, torse::figures::significant(t.seconds, 3))).collect();
                eprintln!("torse: stages: {}", stages.join(", "));
            }
            if let Some(h) = &r.sheet_metal {
                eprintln!(
                    "torse: hint: this looks like sheet metal (thickness {} {}, {} bend(s)); `torse fit {} -o DIR --sheet-metal` unfolds it with bend allowances",
                    torse::pipeline::run::distinct_figures(&h.thickness),
                    r.units,
                    h.bends,
                    input.display()
                );
            }
            if r.status == "over tolerance" {
                let what = if lod.is_some() { "at this level of detail the max deviation" } else { "the faces written lie off the input by up to" };
                eprintln!(
                    "torse: warning: over tolerance: {what} {}, above the tolerance {}; see report.json",
                    len(r.max_deviation, &r.units),
                    len(r.tolerance, &r.units)
                );
            }
            if let Some(d) = r.development.as_ref().filter(|d| d.folds || d.area_error_rel > DEVELOPMENT_WARN || d.max_length_error_rel > DEVELOPMENT_WARN) {
                eprintln!(
                    "torse: warning: the development is not isometric: length error {}, area error {} (relative){}; see report.json",
                    torse::figures::figure(d.max_length_error_rel),
                    torse::figures::figure(d.area_error_rel),
                    if d.folds { ", the fitted surface folds over the part" } else { "" }
                );
            }
            if r.status == "partial" {
                // exit code 3: a partial result was written (see --partial)
                use std::io::Write;
                let _ = std::io::stdout().flush();
                std::process::exit(torse::error::EXIT_PARTIAL);
            }
            Ok(())
        }
        Command::Inspect { input, json, limits } => {
            let (limits, mut step) = limits.limits();
            step.samples_per_face = torse::pipeline::inspect::INSPECT_SAMPLES_PER_FACE;
            let i = {
                let name = input.file_name().map_or_else(|| input.display().to_string(), |n| n.to_string_lossy().into_owned());
                let progress = torse::progress::Progress::new(!quiet, &format!("torse inspect {name}"));
                progress.stage("reading and sampling the faces");
                torse::pipeline::inspect::inspect_with(&input, &limits, &step)?
            };
            if json {
                outln!("{}", serde_json::to_string_pretty(&i)?);
            } else {
                out!("{}", i.to_text(verbose));
            }
            Ok(())
        }
        Command::Cones { input, output, level, form, limits } => {
            let (limits, step) = limits.limits();
            let form = if form == 15 { torse::mra::cone_spline::DeviationForm::SumOfSquares } else { torse::mra::cone_spline::DeviationForm::Integrated };
            let opts = torse::pipeline::cones::ConesOptions { level, form, frame: None, limits, step };
            let r = {
                let name = input.file_name().map_or_else(|| input.display().to_string(), |n| n.to_string_lossy().into_owned());
                let progress = torse::progress::Progress::new(!quiet, &format!("torse cones {name}"));
                progress.stage("fitting the cone spline and writing");
                torse::pipeline::cones::run_cones(&input, &output, &opts)?
            };
            outln!(
                "torse cones: {} cone(s) at level {level}, max deviation {:.3e} {u}, flat area {:.6} {u}^2",
                r["cones"],
                r["max_deviation"].as_f64().unwrap_or(f64::NAN),
                r["flat_area"].as_f64().unwrap_or(f64::NAN),
                u = r["units"].as_str().unwrap_or("")
            );
            for f in r["files"].as_array().into_iter().flatten() {
                outln!("  wrote {}", f.as_str().unwrap_or(""));
            }
            Ok(())
        }
        Command::Convert { input, output, limits } => {
            let (limits, step) = limits.limits();
            torse::pipeline::inspect::convert_with(&input, &output, &limits, &step)?;
            outln!("wrote {}", output.display());
            Ok(())
        }
    }
}
