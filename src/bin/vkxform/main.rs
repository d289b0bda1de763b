//! `vkxform`: list Vulkan devices, benchmark the transforms, transform point files.

mod bench;
mod info;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Bulk 3D transforms on any Vulkan device.
#[derive(Parser)]
#[command(name = "vkxform", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// List every Vulkan device, its limits, and which one vkxform would choose and why.
    Info(info::InfoArgs),
    /// Measure GPU transforms against glam (one thread and all cores) and a memcpy.
    Bench(bench::BenchArgs),
}

/// Exit code when no Vulkan device is usable.
pub const EXIT_NO_DEVICE: u8 = 2;

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Info(a) => info::run(&a),
        Command::Bench(a) => bench::run(&a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("vkxform: {e}");
            match e.downcast_ref::<vkxform::Error>() {
                Some(vkxform::Error::NoDevice { .. }) => ExitCode::from(EXIT_NO_DEVICE),
                _ => ExitCode::FAILURE,
            }
        }
    }
}

/// Errors of the command line: library errors and everything else, with context.
pub type CliResult<T = ()> = Result<T, Box<dyn std::error::Error + Send + Sync>>;
