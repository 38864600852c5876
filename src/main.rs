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
        /// input file (.obj, .gltf, .glb, .step, .stp)
        input: PathBuf,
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
        #[arg(long, value_parser = torse::pipeline::run::Outputs::parse, conflicts_with = "sheet_metal")]
        outputs: Option<torse::pipeline::run::Outputs>,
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
        /// print JSON instead of text
        #[arg(long)]
        json: bool,        #[command(flatten)]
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
        form: u8,        #[command(flatten)]
        limits: LimitArgs,
    },
    /// Convert a tessellation: OBJ / glTF / GLB / STEP in, .obj or .glb out.
    Convert {
        /// input file
        input: PathBuf,
        /// output file (.obj or .glb)
        output: PathBuf,        #[command(flatten)]
        limits: LimitArgs,
    },
}

/// Keeps freed memory for reuse instead of handing it back to the kernel: a run
/// allocates and frees arrays of tens of MB stage after stage, and each fresh
/// mapping costs a page fault per 4 KiB page (~0.15 s of 3.7 s on a 10⁶-vertex
/// fit). glibc serves blocks up to `M_MMAP_THRESHOLD` (32 MiB, its maximum) from
/// its heaps and trims them only above `M_TRIM_THRESHOLD`.
fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets allocator parameters; called before any thread starts
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, i32::MAX);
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

fn main() {
    keep_freed_memory();
    spare_worker();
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

/// Relative length or area error of the development above which `torse fit` warns
/// (an exact development is at rounding, ~1e-12).
const DEVELOPMENT_WARN: f64 = 1e-6;

fn run(cli: Cli) -> Result<()> {
    let quiet = cli.quiet;
    match cli.command {
        Command::Demo { output } => {
            let summary = torse::demo::run(&output)?;
            out!("{summary}");
            Ok(())
        }
        Command::Fit { input, output, sheet_metal: true, k_factor, limits, sheet, .. } => {
            let (_, step) = limits.limits();
            let opts = torse::pipeline::sheet::SheetRunOptions { sheet: torse::sheet::SheetOptions::default().with_k_factor(k_factor), step, sheet_size: sheet };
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
                outln!("  bend {}: r {} angle {:.6}° neutral length {}", b["faces"][0], b["inner_radius"], b["angle_deg"].as_f64().unwrap_or(f64::NAN), b["neutral_length"]);
            }
            for f in r["files"].as_array().into_iter().flatten() {
                outln!("  wrote {}", f.as_str().unwrap_or(""));
            }
            Ok(())
        }
        Command::Fit { input, output, degree, tolerance, allow_cuspidal_edge, lod, partial, outputs, limits, sheet, .. } => {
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
                sheet,
                ..Default::default()
            };
            let r = torse::pipeline::run::run_fit(&input, &output, &opts)?;
            if r.status == "partial" {
                let refused: Vec<&torse::pipeline::run::SegmentReport> = r.segments.iter().filter(|s| s.refusal.is_some()).collect();
                eprintln!("torse: partial result: {} of {} pieces refused (not developable within {:.3e} {}):", refused.len(), r.segments.len(), r.tolerance, r.units);
                for s in &refused {
                    eprintln!("  {}: deviation {:.3e}: {}", s.name, s.max_deviation, s.refusal.as_deref().unwrap_or(""));
                }
            }
            outln!(
                "torse fit: {} segment(s), max deviation {:.3e} {u}, rms {:.3e} {u} (tolerance {:.3e} {u})",
                r.segments.len(),
                r.max_deviation,
                r.rms_deviation,
                r.tolerance,
                u = r.units
            );
            for f in &r.files {
                outln!("  wrote {}", f.display());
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
                eprintln!("torse: warning: over tolerance: {what} {:.3e} {u}, above the tolerance {:.3e} {u}; see report.json", r.max_deviation, r.tolerance, u = r.units);
            }
            if let Some(d) = r.development.as_ref().filter(|d| d.folds || d.area_error_rel > DEVELOPMENT_WARN || d.max_length_error_rel > DEVELOPMENT_WARN) {
                eprintln!(
                    "torse: warning: the development is not isometric: length error {:.3e}, area error {:.3e} (relative){}; see report.json",
                    d.max_length_error_rel,
                    d.area_error_rel,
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
            let i = torse::pipeline::inspect::inspect_with(&input, &limits, &step)?;
            if json {
                outln!("{}", serde_json::to_string_pretty(&i)?);
            } else {
                outln!("{} ({}), {} part(s)", i.path.display(), i.units, i.parts.len());
                for p in &i.parts {
                    outln!("  {}: {} triangles, area {:.6}, {}", p.name, p.triangles, p.area, p.developability);
                }
                for n in &i.notes {
                    outln!("  note: {n}");
                }
                for v in &i.validation {
                    let value: Vec<String> = v.value.iter().map(|x| format!("{x}")).collect();
                    outln!("  validation property {}: {} {} of {}", v.property, v.kind, value.join(", "), v.target);
                }
            }
            Ok(())
        }
        Command::Cones { input, output, level, form, limits } => {
            let (limits, step) = limits.limits();
            let form = if form == 15 {
                torse::mra::cone_spline::DeviationForm::SumOfSquares
            } else {
                torse::mra::cone_spline::DeviationForm::Integrated
            };
            let opts = torse::pipeline::cones::ConesOptions { level, form, frame: None, limits, step };
            let r = torse::pipeline::cones::run_cones(&input, &output, &opts)?;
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
