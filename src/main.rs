//! The `specc` binary: a thin shell over `specc::cli`.

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let cli = specc::cli::Cli::parse();
    // The front end bounds recursion depth, but a deep (legal) formula still recurses
    // through several passes; a large stack keeps that far from the limit.
    let worker = std::thread::Builder::new().stack_size(256 << 20).spawn(move || specc::cli::run(cli));
    match worker {
        Ok(handle) => handle.join().unwrap_or(ExitCode::from(101)),
        Err(e) => {
            eprintln!("error: cannot start the worker thread: {e}");
            ExitCode::from(1)
        }
    }
}
