//! `dexmorph`: offsetting solids for fabrication on dexel (ray) representations.
//!
//! Every command prints human text, or one JSON object with `--json`; exits 0 on success and
//! 2 on bad input with a one-line reason on stderr; never leaves a partial output file.

mod cmd_demo;
mod cmd_dexelize;
mod cmd_export;
mod cmd_info;
mod cmd_offset;
mod cmd_render;
mod cmd_slice;
mod model;
mod output;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{ArgMatches, CommandFactory, FromArgMatches, Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "dexmorph",
    version,
    about = "Offset solids for fabrication on ray representations"
)]
struct Cli {
    /// No progress bars.
    #[arg(long, short, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Describe a mesh (size, bounding box, closedness, orientation, volume), a dexel grid
    /// (frame, intervals, volume, bounding box, metadata), a voxel file (dimensions, spacing,
    /// affine, voxels inside, bounding box) or a scene (nodes, leaves, bounding box).
    Info {
        /// The mesh (.stl, .obj, .ply or .3mf), dexel grid (.dex), voxel file (.npy, .nii,
        /// .nii.gz or .nrrd) or scene (.json).
        model: PathBuf,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        scale: model::Scale,
        #[command(flatten)]
        voxels: model::VoxelArgs,
        #[command(flatten)]
        inside: model::InsideArgs,
    },
    /// Sample a mesh (or resample a dexel grid) along a grid of parallel rays; optionally dilate
    /// or erode along the rays.
    Dexelize(cmd_dexelize::Args),
    /// Dilate, erode, open or close a solid by a zonotope (a ball approximation or a tool).
    Offset(cmd_offset::Args),
    /// Draw a shaded picture of a solid (PNG): one view, a turntable, or two side by side.
    Render(cmd_render::Args),
    /// Slice a solid into layers for a printer: PNG or SVG per layer and a manifest, in a
    /// zip archive or a folder.
    Slice(cmd_slice::Args),
    /// Write a closed triangle mesh of a solid's dexel volume (STL, OBJ, PLY or 3MF).
    Export(cmd_export::Args),
    /// Run the demonstration job on the built-in model and write its results to a folder.
    Demo {
        /// Output folder.
        #[arg(short, long, default_value = "demo-out")]
        output: PathBuf,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
    },
}

fn run(cli: Cli, matches: &ArgMatches) -> anyhow::Result<()> {
    let ui = output::Ui::new(cli.quiet);
    match cli.command {
        Command::Info { model, json, scale, voxels, inside } => {
            cmd_info::run(&model, json, scale, &voxels, inside, &ui)
        }
        Command::Dexelize(args) => {
            let sub = matches.subcommand_matches("dexelize").unwrap_or(matches);
            cmd_dexelize::run(&args, sub, &ui)
        }
        Command::Offset(args) => {
            let sub = matches.subcommand_matches("offset").unwrap_or(matches);
            cmd_offset::run(&args, sub, &ui)
        }
        Command::Render(args) => cmd_render::run(&args, &ui),
        Command::Slice(args) => cmd_slice::run(&args, &ui),
        Command::Export(args) => cmd_export::run(&args, &ui),
        Command::Demo { output, json } => cmd_demo::run(&output, json, &ui),
    }
}

fn main() -> ExitCode {
    // A closed stdout (`dexmorph ... | head`) ends the process quietly, as for other Unix
    // tools, instead of making the next print panic.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let matches = Cli::command().get_matches();
    let cli = match Cli::from_arg_matches(&matches) {
        Ok(cli) => cli,
        Err(e) => e.exit(),
    };
    match run(cli, &matches) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let cancelled =
                e.chain().any(|c| matches!(c.downcast_ref(), Some(dexmorph::Error::Cancelled)));
            eprintln!("dexmorph: error: {}", one_line(&e));
            ExitCode::from(if cancelled { 130 } else { 2 })
        }
    }
}

/// The error and its causes on one line, each said once: a cause whose text its error
/// already shows (an OS error inside "cannot read FILE: ...") is left out, and so is a context
/// (a file name) that the message after it repeats.
fn one_line(e: &anyhow::Error) -> String {
    let parts: Vec<String> = e.chain().map(|c| c.to_string().replace('\n', " ")).collect();
    let mut kept: Vec<&str> = Vec::new();
    for (k, part) in parts.iter().enumerate() {
        let shown = kept.iter().any(|p| p.contains(part.as_str()));
        let repeated = parts.get(k + 1).is_some_and(|next| next.contains(part.as_str()));
        if !shown && !repeated {
            kept.push(part);
        }
    }
    kept.join(": ")
}
