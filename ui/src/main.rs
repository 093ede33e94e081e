//! `tapmo`: with no subcommand, the desktop app; with one, the engine headless (like `blender -b`).

/// `println!` for what a command prints: a closed pipe (`tapmo inspect x.glb | head`) ends the program
/// quietly instead of panicking. Files are always written before their report is printed.
macro_rules! outln {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        if let Err(e) = writeln!(std::io::stdout(), $($t)*) {
            if e.kind() == std::io::ErrorKind::BrokenPipe {
                std::process::exit(0);
            }
        }
    }};
}

mod app;
mod cli;

use clap::Parser;

fn main() -> anyhow::Result<()> {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "warn".into()),
        )
        .with_writer(std::io::stderr)
        .init();
    let args = cli::Args::parse();
    match args.command {
        None => app::run(args.open),
        Some(cmd) => cli::run(cmd),
    }
}
