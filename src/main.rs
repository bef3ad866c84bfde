//! `glass-ahrs`: arguments, error reporting, dispatch. See [`glass_ahrs::cli`].

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = glass_ahrs::cli::Cli::parse();
    match glass_ahrs::cli::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", sentence(&e));
            ExitCode::FAILURE
        }
    }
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
