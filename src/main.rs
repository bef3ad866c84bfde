//! `glass-ahrs`: arguments, error reporting, dispatch. See [`glass_ahrs::cli`].

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    // A reader that closes the pipe early (`glass-ahrs eval f.mcap | head -1`) makes
    // `println!` panic; that is no fault of ours: end quietly, as a tool killed by SIGPIPE
    // would, with status 141, after the unwinding has removed any unfinished output file.
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if !broken_pipe(info.payload()) {
            default_hook(info);
        }
    }));
    let cli = glass_ahrs::cli::Cli::parse();
    match std::panic::catch_unwind(|| glass_ahrs::cli::run(cli)) {
        Ok(Ok(())) => ExitCode::SUCCESS,
        Ok(Err(e)) => {
            eprintln!("error: {}", sentence(&e));
            ExitCode::FAILURE
        }
        Err(payload) if broken_pipe(&*payload) => ExitCode::from(141),
        Err(payload) => std::panic::resume_unwind(payload),
    }
}

/// The panic of a `print!` to a stdout whose reader has gone.
fn broken_pipe(payload: &(dyn std::any::Any + Send)) -> bool {
    let text = payload
        .downcast_ref::<String>()
        .map(String::as_str)
        .or_else(|| payload.downcast_ref::<&str>().copied())
        .unwrap_or("");
    text.starts_with("failed printing to stdout") && text.contains("Broken pipe")
}

/// The error and its causes in one line, each said once: a cause whose text the message
/// already holds (an error that prints its source, as `RecordError::Io` does) is not
/// repeated.
fn sentence(e: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in e.chain() {
        let part = cause.to_string();
        if text.contains(&part) {
            continue;
        }
        if !text.is_empty() {
            text.push_str(": ");
        }
        text.push_str(&part);
    }
    text
}
