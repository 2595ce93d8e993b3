//! Command-line parsing and the subcommands.

mod args;
mod bake;
mod bench;
mod crowd;
mod demo;
mod eval;
mod gltf;
mod info;
mod output;
mod plot;
mod progress;
mod render;
mod table;
mod texture;
mod usd;
mod velocity;

pub use output::partials::on_signals;
pub use output::stdout_closed;

use clap::{Parser, Subcommand};
use inbetween::Result;

/// Fills in the in-between frames of keyframed animation, on the GPU or the CPU.
///
/// With no subcommand it runs the crowd demo on built-in random paths.
#[derive(Parser, Debug)]
#[command(name = "inbetween", version, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// No progress bars (they are drawn on standard error only when it is a
    /// terminal) and no notices (such as which adapter runs); errors are
    /// still printed.
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    quiet: u8,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Evaluate every channel of a keyframe file at a list of times.
    #[command(
        after_help = "Examples:\n  inbetween eval examples/walk.json --samples 5\n  inbetween eval examples/rig.glb --times 0:1:0.25 --derivative --format json -o rig.json"
    )]
    Eval(eval::EvalArgs),
    /// Arc length of one channel, with its table.
    #[command(
        after_help = "Example:\n  inbetween arclength examples/walk.json --channel position --method uniform --intervals 64"
    )]
    Arclength(velocity::ArclengthArgs),
    /// Positions at constant speed or eased, one row per frame.
    #[command(
        after_help = "Example:\n  inbetween sample examples/walk.json --channel position --frames 120 --profile ease:0.2,0.8 --derivative"
    )]
    Sample(velocity::SampleArgs),
    /// Draw the channels of a file as an SVG or PNG picture.
    #[command(
        after_help = "Examples:\n  inbetween plot examples/walk.json -o walk.svg\n  inbetween plot examples/walk.json --channel position -o walk.png"
    )]
    Plot(plot::PlotArgs),
    /// A crowd file's agents at every frame as a table, a USD point
    /// instancer, trails or an animation drawn on the GPU (--render);
    /// without a file, the demo: many agents on random paths, GPU and CPU
    /// side by side.
    #[command(
        after_help = "Examples:\n  inbetween crowd examples/crowd.json --frames 600 --format npy -o crowd.npy\n  inbetween crowd examples/crowd.json --frames 240 --fps 24 -o crowd.usda\n  inbetween crowd examples/crowd.json --render crowd.gif --frames 96 --fps 24 --size 480x270\n  inbetween crowd --agents 10000 --frames 30 -o trails.png"
    )]
    Crowd(crowd::CrowdArgs),
    /// The GPU adapter, backend and limits wgpu reports (or why there is
    /// none); with a glTF file, its animations and channels.
    #[command(after_help = "Examples:\n  inbetween info\n  inbetween info examples/rig.glb")]
    Info(info::InfoArgs),
    /// Measure this machine's write bandwidth, then every variant side by side.
    #[command(after_help = "Example:\n  inbetween bench --quick --format json -o bench.json")]
    Bench(bench::BenchArgs),
    /// Bake a keyframe file into a glTF animation that every engine plays.
    #[command(
        after_help = "Examples:\n  inbetween bake examples/kochanek-bartels.json -o kb.glb\n  inbetween bake examples/polynomial.json -o poly.gltf --max-error 1e-5\n  inbetween bake examples/walk.json -o walk.glb --profile ease:0.2,0.8"
    )]
    Bake(bake::BakeArgs),
    /// A skin's skinning matrices for every frame of an animation as a bone
    /// texture (OpenEXR f32 or 16-bit PNG) and a JSON sidecar.
    #[command(
        after_help = "Examples:\n  inbetween bake-texture examples/skinned.gltf --animation wave --fps 30 -o wave.exr\n  inbetween bake-texture model.glb --animation walk --fps 60 -o walk.png --skin hero"
    )]
    BakeTexture(texture::TextureArgs),
    /// Print a completion script for a shell (bash, zsh, fish, elvish, powershell).
    #[command(
        after_help = "Example:\n  inbetween completions bash > ~/.local/share/bash-completion/completions/inbetween"
    )]
    Completions {
        /// The shell.
        shell: clap_complete::Shell,
    },
}

/// Runs the parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    progress::set_quiet(cli.quiet > 0);
    match cli.command {
        None => demo::run(&crowd::CrowdArgs::default()),
        Some(Command::Eval(a)) => eval::run(&a),
        Some(Command::Arclength(a)) => velocity::arclength(&a),
        Some(Command::Sample(a)) => velocity::sample(&a),
        Some(Command::Plot(a)) => plot::run(&a.file, &a.output, &a.channel),
        Some(Command::Crowd(a)) => match &a.file {
            Some(file) => crowd::run(&a, file),
            None => demo::run(&a),
        },
        Some(Command::Info(a)) => info::run(&a),
        Some(Command::Bench(a)) => bench::run(&a),
        Some(Command::Bake(a)) => bake::run(&a),
        Some(Command::BakeTexture(a)) => texture::run(&a),
        Some(Command::Completions { shell }) => {
            let mut cmd = <Cli as clap::CommandFactory>::command();
            let mut buf = vec![];
            clap_complete::generate(shell, &mut cmd, "inbetween", &mut buf);
            output::emit_bytes(None, &buf)
        }
    }
}
