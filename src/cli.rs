//! Command-line definitions (clap) — LANGUAGE.md §2. Nothing here runs anything.

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser, Debug)]
#[command(
    name = "fglc",
    version,
    about = "Compile and verify functionally graded B-spline lattice parts for additive manufacturing"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

/// The most worker threads a run may ask for: far above any core count fglc gains from
/// (the solver's team never exceeds the cores), and low enough that starting them is
/// instant.
pub const MAX_THREADS: u16 = 256;

/// Options shared by the commands that run pipeline stages.
#[derive(Args, Debug, Clone)]
pub struct RunOptions {
    /// Write outputs into DIR instead of the spec file's folder.
    #[arg(short = 'o', long = "out-dir", value_name = "DIR")]
    pub out_dir: Option<PathBuf>,
    /// Number of worker threads, 1 to 256 (default: all cores).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..=MAX_THREADS as i64))]
    pub threads: Option<u16>,
    /// No progress bars and no summary.
    #[arg(long)]
    pub quiet: bool,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run the whole pipeline: optimize, grade, build cells, weld, verify, write outputs.
    Build {
        spec: PathBuf,
        #[command(flatten)]
        run: RunOptions,
    },
    /// Parse, check and run the topology optimizer only.
    Optimize {
        spec: PathBuf,
        #[command(flatten)]
        run: RunOptions,
    },
    /// Build one standalone unit cell.
    Cell {
        /// Strut diameter, mm.
        #[arg(long)]
        diameter: f64,
        /// Cell topology: bcc, bccz, fcc, fccz or octet.
        #[arg(long = "cell", value_name = "NAME", default_value = "bcc")]
        cell: String,
        /// Cell edge length, mm.
        #[arg(long, default_value_t = 1.0)]
        size: f64,
        /// Sides P of the strut control polygons.
        #[arg(long, default_value_t = 8)]
        sides: usize,
        /// Chord tolerance, mm (default: size / 100).
        #[arg(long)]
        tolerance: Option<f64>,
        /// Output mesh file (format by extension).
        #[arg(short = 'o', long = "output", value_name = "FILE")]
        output: Option<PathBuf>,
        /// Print the summary as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Parse and check a spec.
    Check { spec: PathBuf },
    /// Print the lowered IR of a spec as stable text.
    Ir { spec: PathBuf },
    /// Verify a mesh file (STL, OBJ, PLY, OFF, 3MF).
    Verify {
        mesh: PathBuf,
        /// Also check the DFAM limits of this spec.
        #[arg(long)]
        spec: Option<PathBuf>,
        /// Print `{ "mesh": {...}, "verify": {...} }` as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Rewrite a spec in canonical layout.
    Fmt {
        spec: PathBuf,
        /// Do not write; exit 1 if the file is not canonical.
        #[arg(long)]
        check: bool,
    },
}
