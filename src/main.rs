//! The `bvh2gltf` command: parses arguments, calls the library, prints, sets the exit code.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};

use bvh2gltf::body::orient::Given;
use bvh2gltf::bvh::PositionReading;
use bvh2gltf::inspect::{self, FrameSelection};
use bvh2gltf::space::{SignedAxis, Units};

/// Turns a 3D body scan and a BVH motion capture into a skinned, animated glTF 2.0 file.
#[derive(Debug, Parser)]
#[command(name = "bvh2gltf", version, args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// The body scan: OBJ, PLY, STL, glTF or GLB (told apart by their content).
    #[arg(required = true)]
    scan: Option<PathBuf>,
    /// The motion capture (BVH).
    #[arg(required = true)]
    bvh: Option<PathBuf>,
    /// The output: `.glb`, or `.gltf` with a `.bin` beside it.
    #[arg(required = true)]
    out: Option<PathBuf>,
    #[command(flatten)]
    orientation: OrientationArgs,
    /// A TOML file naming the BVH joint of any role: `leftUpperArm = "LeftArm"`.
    #[arg(long, value_name = "FILE.toml")]
    map: Option<PathBuf>,
    /// Frames the check compares: nine spread over the motion, or all.
    #[arg(long, value_enum, default_value_t = FramesArg::Spread)]
    check_frames: FramesArg,
    /// How the skin is weighted: smooth (distances inside the body) or the paper's regions.
    #[arg(long, value_enum, default_value_t = WeightsArg::Smooth)]
    weights: WeightsArg,
    /// A garment fitted to the scan, in the scan's coordinates and units (in any of the scan's
    /// formats), written as a mesh of its own on the same skin; repeat for several.
    #[arg(long, value_name = "GARMENT")]
    garment: Vec<PathBuf>,
    /// Where the feet touch the floor: as the motion has them, or held in place while
    /// planted (with the soles on y = 0).
    #[arg(long, value_enum, default_value_t = FeetArg::Free)]
    feet: FeetArg,
    /// Where the legs would pass through each other (a narrow walk on fuller legs), or the
    /// hands sink into the hips: turned out at the hips and shoulders just enough to stay
    /// apart, or as the motion has them.
    #[arg(long, value_enum, default_value_t = LegsArg::Apart)]
    legs: LegsArg,
    /// Resample the motion to N keys a second (rotations by slerp, translations linearly).
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    fps: Option<f64>,
    /// Drop keys while every vertex stays within E millimetres of the full-rate deformation
    /// at every frame time (checked after writing).
    #[arg(long, value_name = "E", value_parser = positive_mm, allow_negative_numbers = true)]
    max_error_mm: Option<f32>,
    /// Write the measurements, mapping, coincidence table, weights, garments, motion and
    /// check as JSON.
    #[arg(long, value_name = "FILE.json")]
    report: Option<PathBuf>,
    /// Print nothing but errors and warnings.
    #[arg(long)]
    quiet: bool,
}

/// What a user may fix instead of letting the scan's units and axes be guessed.
#[derive(Debug, Clone, Copy, clap::Args)]
struct OrientationArgs {
    /// The scan's length unit, instead of guessing: m, dm, cm, mm or in.
    #[arg(long)]
    units: Option<Units>,
    /// The scan's up axis, instead of guessing: +y, -z, ...
    #[arg(long, allow_hyphen_values = true)]
    up: Option<SignedAxis>,
    /// The axis the scan faces, instead of guessing.
    #[arg(long, allow_hyphen_values = true)]
    front: Option<SignedAxis>,
}

impl OrientationArgs {
    fn given(self) -> Given {
        Given { up: self.up, front: self.front, units: self.units }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum FramesArg {
    /// Nine frames from first to last.
    Spread,
    /// Every frame.
    All,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum FeetArg {
    /// As the motion has them.
    Free,
    /// Planted feet held in place by IK on the legs.
    Lock,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum LegsArg {
    /// Turned out at the hips (and the arms at the shoulders) just enough that the limbs, and
    /// the garments on them, stay apart.
    Apart,
    /// As the motion has them.
    Free,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum WeightsArg {
    /// Smooth weights from distances measured inside the voxelised body.
    Smooth,
    /// The paper's rigid regions with equal shares at their boundaries.
    Paper,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Summarise a BVH file: joints, channels, frames, up axis, height; pose chosen frames.
    Inspect {
        /// The BVH file.
        file: PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
        /// Frames to pose, 0-based: `0,10,99`, ranges `20-30`, or `all`.
        #[arg(long, value_name = "LIST")]
        frames: Option<FrameSelection>,
        /// How position channels combine with OFFSETs.
        #[arg(long, value_enum, default_value_t = ReadingArg::Auto)]
        position_reading: ReadingArg,
    },
    /// Measure a body scan: units, axes, pose, landmarks and the body skeleton.
    Measure {
        /// The body scan: OBJ, PLY, STL, glTF or GLB (told apart by their content).
        scan: PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        orientation: OrientationArgs,
        /// Also write the skeleton, in the scan's coordinates, as OBJ lines and markers.
        #[arg(long, value_name = "OUT.obj")]
        skeleton: Option<PathBuf>,
    },
    /// Verify a written glTF file with the reference skinner.
    Check {
        /// The glTF or GLB file.
        file: PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum ReadingArg {
    /// Decide from the first frame (values at their OFFSETs mean absolute).
    Auto,
    /// Values are added to the OFFSET.
    Displacement,
    /// Values replace the OFFSET.
    Absolute,
}

/// A length in millimetres above 0.
fn positive_mm(text: &str) -> Result<f32, String> {
    match text.parse::<f32>() {
        Ok(mm) if mm.is_finite() && mm > 0.0 => Ok(mm),
        _ => Err(format!("expected a length in millimetres above 0, found {text:?}")),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(code) => code,
        Err(err) => {
            // Each error's message already ends with what caused it (the system's words for
            // a file that cannot be read), so it is one line.
            eprintln!("bvh2gltf: error: {err}");
            ExitCode::from(err.exit_code())
        }
    }
}

fn run(cli: Cli) -> bvh2gltf::Result<ExitCode> {
    match cli.command {
        Some(Command::Inspect { file, json, frames, position_reading }) => {
            let bvh = bvh2gltf::bvh::read(&file)?;
            for w in &bvh.warnings {
                eprintln!("bvh2gltf: warning: {}: {w}", file.display());
            }
            let reading = match position_reading {
                ReadingArg::Auto => None,
                ReadingArg::Displacement => Some(PositionReading::Displacement),
                ReadingArg::Absolute => Some(PositionReading::Absolute),
            };
            let summary = inspect::summarize(&bvh, &frames.unwrap_or_default(), reading)
                .map_err(|problem| bvh2gltf::Error::Usage { path: Some(file.clone()), problem })?;
            print_either(json, &summary, || summary.to_text())?;
            Ok(ExitCode::SUCCESS)
        }
        Some(Command::Measure { scan, json, orientation, skeleton }) => {
            let (body, survey) = bvh2gltf::scan::survey(&scan, orientation.given())?;
            for w in &survey.warnings {
                eprintln!("bvh2gltf: warning: {}: {w}", scan.display());
            }
            if let Some(out) = skeleton {
                bvh2gltf::scan::write_skeleton(&body, &out)?;
            }
            print_either(json, &survey, || survey.to_text())?;
            Ok(ExitCode::SUCCESS)
        }
        Some(Command::Check { file, json }) => {
            let checked = bvh2gltf::check::read(&file)?.check();
            if json {
                println!("{}", to_json(&checked)?);
            } else {
                println!("{}: {}", file.display(), checked.report.summary());
                for (mesh, strain) in &checked.strain {
                    println!("  {mesh}: {}", strain.summary());
                }
            }
            match checked.report.first_failure() {
                None => Ok(ExitCode::SUCCESS),
                Some(problem) => Err(bvh2gltf::Error::Check { path: file, problem }),
            }
        }
        None => convert(cli),
    }
}

/// Prints `value` as JSON, or its text form.
fn print_either<T: serde::Serialize>(json: bool, value: &T, text: impl FnOnce() -> String) -> bvh2gltf::Result<()> {
    if json {
        println!("{}", to_json(value)?);
    } else {
        print!("{}", text());
    }
    Ok(())
}

fn to_json<T: serde::Serialize>(value: &T) -> bvh2gltf::Result<String> {
    serde_json::to_string_pretty(value).map_err(|e| bvh2gltf::Error::usage("a value JSON can hold", e.to_string()))
}

fn convert(cli: Cli) -> bvh2gltf::Result<ExitCode> {
    let (Some(scan), Some(bvh), Some(out)) = (cli.scan, cli.bvh, cli.out) else {
        return Err(bvh2gltf::Error::usage("SCAN BVH OUT", "fewer arguments"));
    };
    let map = match &cli.map {
        Some(path) => bvh2gltf::fit::map::read_map(path)?,
        None => Default::default(),
    };
    let options = bvh2gltf::convert::Options {
        scan,
        bvh,
        out,
        given: cli.orientation.given(),
        map,
        check_frames: match cli.check_frames {
            FramesArg::Spread => bvh2gltf::convert::CheckFrames::Spread,
            FramesArg::All => bvh2gltf::convert::CheckFrames::All,
        },
        weights: match cli.weights {
            WeightsArg::Smooth => bvh2gltf::skin::Method::Smooth,
            WeightsArg::Paper => bvh2gltf::skin::Method::Paper,
        },
        report: cli.report.clone(),
        garments: cli.garment.clone(),
        fps: cli.fps,
        max_error_mm: cli.max_error_mm,
        feet: match cli.feet {
            FeetArg::Free => bvh2gltf::convert::Feet::Free,
            FeetArg::Lock => bvh2gltf::convert::Feet::Lock,
        },
        legs: match cli.legs {
            LegsArg::Apart => bvh2gltf::convert::Legs::Apart,
            LegsArg::Free => bvh2gltf::convert::Legs::Free,
        },
    };
    // A bar over the stages, naming the current one, on a terminal only.
    let spinner = (!cli.quiet && std::io::IsTerminal::is_terminal(&std::io::stderr())).then(|| {
        let bar = indicatif::ProgressBar::new(bvh2gltf::convert::stage_count(&options));
        if let Ok(style) = indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} {msg}") {
            bar.set_style(style);
        }
        bar.enable_steady_tick(std::time::Duration::from_millis(100));
        bar
    });
    let mut started = 0u64;
    let result = bvh2gltf::convert::convert_with_progress(&options, &mut |stage| {
        if let Some(bar) = &spinner {
            bar.set_position(started);
            bar.set_message(stage.to_owned());
        }
        started += 1;
    });
    if let Some(bar) = &spinner {
        bar.finish_and_clear();
    }
    let done = result?;
    for w in &done.warnings {
        eprintln!("bvh2gltf: warning: {w}");
    }
    let check = &done.report.check;
    if !cli.quiet {
        println!("{}", done.summary());
    }
    if check.passed {
        return Ok(ExitCode::SUCCESS);
    }
    let problem = match check.file.first_failure() {
        Some(problem) => problem,
        None => bvh2gltf::error::Mismatch::new(
            format!("the file to deform as the motion within {:.1} mm", check.tolerance_mm),
            format!("{:.4} mm", check.max_difference_mm),
        ),
    };
    Err(bvh2gltf::Error::Check { path: done.out, problem })
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn verify_cli() {
        Cli::command().debug_assert();
    }

    #[test]
    fn conversion_and_subcommands_parse() {
        let cli = Cli::try_parse_from(["bvh2gltf", "a.obj", "b.bvh", "c.glb"]).unwrap();
        assert_eq!(cli.out, Some(PathBuf::from("c.glb")));
        let cli = Cli::try_parse_from(["bvh2gltf", "inspect", "b.bvh", "--json", "--frames", "0,2"]).unwrap();
        assert!(matches!(
            cli.command,
            Some(Command::Inspect { json: true, frames: Some(FrameSelection::List(ref f)), .. }) if f == &[0, 2]
        ));
        assert!(Cli::try_parse_from(["bvh2gltf", "a.obj", "b.bvh"]).is_err());
        assert!(Cli::try_parse_from(["bvh2gltf", "inspect", "b.bvh", "--frames", "x"]).is_err());
    }
}
