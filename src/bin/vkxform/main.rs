//! `vkxform`: list Vulkan devices, benchmark the transforms, transform point files, play glTF
//! animation clips.

mod animate;
mod animate_out;
mod apply;
mod apply_help;
mod apply_matrix;
mod apply_ops;
mod bench;
mod coords;
mod device_start;
mod glb_out;
mod info;
mod model_info;
mod npy_out;
mod output;
mod ply_out;
mod signals;

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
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
    /// List every Vulkan device, its limits, and which one vkxform would choose and why; or,
    /// given a glTF model, its clips, joints and vertices.
    Info(info::InfoArgs),
    /// Measure GPU transforms against glam (one thread and all cores) and a memcpy.
    Bench(bench::BenchArgs),
    /// Transform every point of a PLY, NPY or xyz32 file on the GPU (transforms in the order given).
    Apply(apply::ApplyArgs),
    /// Play a glTF clip on the GPU and write every frame's skinned vertices: a .npy array,
    /// one .ply per frame, or a .glb.
    Animate(animate::AnimateArgs),
}

/// Exit code when no Vulkan device is usable, or the arguments or environment cannot be used.
pub const EXIT_NO_DEVICE: u8 = 2;

fn main() -> ExitCode {
    // Parsed through `ArgMatches` so that `apply` can recover the order of its options.
    let matches = Cli::command().get_matches();
    let cli = Cli::from_arg_matches(&matches).unwrap_or_else(|e| e.exit());
    let result = match cli.command {
        Command::Info(a) => info::run(&a),
        Command::Bench(a) => bench::run(&a),
        Command::Animate(a) => animate::run(&a),
        Command::Apply(a) => match matches.subcommand_matches("apply") {
            Some(m) => apply::run(&a, m),
            None => Err("internal error: no matches for `apply`".into()),
        },
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("vkxform: {e}");
            if let Some(i) = e.downcast_ref::<signals::Interrupted>() {
                return ExitCode::from(i.exit_code());
            }
            if e.downcast_ref::<UsageError>().is_some() {
                return ExitCode::from(EXIT_NO_DEVICE);
            }
            match e.downcast_ref::<vkxform::Error>() {
                Some(vkxform::Error::NoDevice { .. }) => ExitCode::from(EXIT_NO_DEVICE),
                _ => ExitCode::FAILURE,
            }
        }
    }
}

/// The device options of every subcommand: the environment's (`GpuOptions::from_env`), with
/// `device` (a `--device` selector: index, name substring, `uuid:` or `pci:`), when given, replacing its device.
/// A malformed `VKXFORM_*` variable is a [`UsageError`] (exit 2).
pub fn gpu_options(device: Option<&str>) -> CliResult<vkxform::GpuOptions> {
    let mut options = vkxform::GpuOptions::from_env().map_err(|e| UsageError(e.to_string()))?;
    if let Some(s) = device {
        options.device = Some(vkxform::DeviceSelector::try_parse(s).map_err(|e| UsageError(e.to_string()))?);
    }
    Ok(options)
}

/// A command line or environment that cannot be used as given (exit 2, as for bad arguments).
#[derive(Debug)]
pub struct UsageError(pub String);

impl std::fmt::Display for UsageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for UsageError {}

/// Errors of the command line: library errors and everything else, with context.
pub type CliResult<T = ()> = Result<T, Box<dyn std::error::Error + Send + Sync>>;
