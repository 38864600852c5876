//! The `torse` command line: parses arguments and calls the library.
use anyhow::Result;
use clap::{Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser)]
#[command(name = "torse", version, about = "Developable surfaces for manufacturing: fit, convert, unfold")]
struct Cli {
    #[command(subcommand)]
    command: Command,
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
        /// largest allowed point-to-surface distance, in model units (default 1e-3 of the bounding-box diagonal)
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
    },
    /// Show what a file holds and how developable each part is.
    Inspect {
        /// input file
        input: PathBuf,
        /// print JSON instead of text
        #[arg(long)]
        json: bool,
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
    },
    /// Convert a tessellation: OBJ / glTF / GLB / STEP in, .obj or .glb out.
    Convert {
        /// input file
        input: PathBuf,
        /// output file (.obj or .glb)
        output: PathBuf,
    },
}

fn main() {
    let cli = Cli::parse();
    if let Err(e) = run(cli) {
        eprintln!("torse: error: {e:#}");
        std::process::exit(1);
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Demo { output } => {
            let summary = torse::demo::run(&output)?;
            print!("{summary}");
            Ok(())
        }
        Command::Fit { input, output, sheet_metal: true, k_factor, .. } => {
            let opts = torse::pipeline::sheet::SheetRunOptions {
                sheet: torse::sheet::SheetOptions::default().with_k_factor(k_factor),
                ..Default::default()
            };
            let r = torse::pipeline::sheet::run_sheet_metal(&input, &output, &opts)?;
            let sm = &r["sheet_metal"];
            println!(
                "torse fit --sheet-metal: thickness {} {u}, K-factor {}, {} bend(s)",
                sm["thickness"],
                sm["k_factor"],
                sm["bends"].as_array().map_or(0, |b| b.len()),
                u = r["units"].as_str().unwrap_or("")
            );
            for b in sm["bends"].as_array().into_iter().flatten() {
                println!("  bend {}: r {} angle {:.6}° neutral length {}", b["faces"][0], b["inner_radius"], b["angle_deg"].as_f64().unwrap_or(f64::NAN), b["neutral_length"]);
            }
            for f in r["files"].as_array().into_iter().flatten() {
                println!("  wrote {}", f.as_str().unwrap_or(""));
            }
            Ok(())
        }
        Command::Fit { input, output, degree, tolerance, allow_cuspidal_edge, lod, .. } => {
            let opts = torse::pipeline::run::PipelineOptions {
                degree,
                tolerance,
                keep_cuspidal_edge_out: !allow_cuspidal_edge,
                lod,
                ..Default::default()
            };
            let r = torse::pipeline::run::run_fit(&input, &output, &opts)?;
            println!(
                "torse fit: {} segment(s), max deviation {:.3e} {u}, rms {:.3e} {u} (tolerance {:.3e} {u})",
                r.segments.len(),
                r.max_deviation,
                r.rms_deviation,
                r.tolerance,
                u = r.units
            );
            for f in &r.files {
                println!("  wrote {}", f.display());
            }
            Ok(())
        }
        Command::Inspect { input, json } => {
            let i = torse::pipeline::inspect::inspect(&input)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&i)?);
            } else {
                println!("{} ({}), {} part(s)", i.path.display(), i.units, i.parts.len());
                for p in &i.parts {
                    println!("  {}: {} triangles, area {:.6}, {}", p.name, p.triangles, p.area, p.developability);
                }
                for n in &i.notes {
                    println!("  note: {n}");
                }
            }
            Ok(())
        }
        Command::Cones { input, output, level, form } => {
            let form = if form == 15 {
                torse::mra::cone_spline::DeviationForm::SumOfSquares
            } else {
                torse::mra::cone_spline::DeviationForm::Integrated
            };
            let opts = torse::pipeline::cones::ConesOptions { level, form, frame: None };
            let r = torse::pipeline::cones::run_cones(&input, &output, &opts)?;
            println!(
                "torse cones: {} cone(s) at level {level}, max deviation {:.3e} {u}, flat area {:.6} {u}^2",
                r["cones"],
                r["max_deviation"].as_f64().unwrap_or(f64::NAN),
                r["flat_area"].as_f64().unwrap_or(f64::NAN),
                u = r["units"].as_str().unwrap_or("")
            );
            for f in r["files"].as_array().into_iter().flatten() {
                println!("  wrote {}", f.as_str().unwrap_or(""));
            }
            Ok(())
        }
        Command::Convert { input, output } => {
            torse::pipeline::inspect::convert(&input, &output)?;
            println!("wrote {}", output.display());
            Ok(())
        }
    }
}
