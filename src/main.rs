//! `simbench`: a physics-simulation testbed for the variable-speed, contact-rich
//! imitation learning of Sakaino et al. See README.md and ARCHITECTURE.md.

use std::process::ExitCode;

use clap::Parser;

mod cli;
mod dataset_plot;
mod plot;
mod progress;
mod record;
mod shipped;
mod sweep_report;
mod training;

/// Training allocates and frees tens of megabytes per mini-batch; glibc's malloc hands
/// such blocks back to the kernel each time, and the page faults of getting them again
/// cost a fifth of the training time. mimalloc keeps them.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> ExitCode {
    // Ctrl-C, SIGTERM and SIGHUP end a run cleanly: the loops see the request at their
    // next tick, and the process exits with 128 + the signal's number. Failing to
    // install the handler is not fatal.
    policies::fix_thread_count();
    install_signal_handler();
    if let Err(err) = shipped::choose_data_root() {
        eprintln!("error: {}", one_line(&err));
        return ExitCode::FAILURE;
    }
    let args = match cli::Cli::try_parse() {
        Ok(args) => args,
        Err(err) if !err.use_stderr() => {
            // --help and --version
            let _ = err.print();
            return ExitCode::SUCCESS;
        }
        Err(err) => {
            // clap explains a usage error in several lines; keep the one that names the
            // offending value (with the names it lists after a colon) and point at --help.
            eprintln!(
                "{} (see `simbench --help`)",
                usage_line(&err.render().to_string())
            );
            return ExitCode::from(2);
        }
    };
    let result = cli::run(args);
    if let Err(err) = &result {
        eprintln!("error: {}", one_line(err));
    }
    match (experiments::interrupt::requested_by_signal(), result) {
        (Some(signal), _) => ExitCode::from(signal_exit_code(signal)),
        (None, Ok(())) => ExitCode::SUCCESS,
        (None, Err(_)) => ExitCode::FAILURE,
    }
}

/// The shell's exit status for a process stopped by `signal`: 128 + its number.
fn signal_exit_code(signal: i32) -> u8 {
    u8::try_from(128 + signal).unwrap_or(u8::MAX)
}

/// Turns SIGINT, SIGTERM and SIGHUP into a stop request, on a thread of their own.
fn install_signal_handler() {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]) else {
        return;
    };
    let _ = std::thread::Builder::new()
        .name("signals".into())
        .spawn(move || {
            for signal in signals.forever() {
                experiments::interrupt::request_by_signal(signal);
            }
        });
}

/// The first line of clap's usage error, with the indented list that follows it when
/// it ends in a colon ("the following required arguments were not provided:").
fn usage_line(rendered: &str) -> String {
    let mut lines = rendered.lines();
    let mut line = lines
        .next()
        .unwrap_or("error: invalid arguments")
        .trim_end()
        .to_string();
    if line.ends_with(':') {
        let listed: Vec<&str> = lines
            .take_while(|l| l.starts_with(' '))
            .map(str::trim)
            .collect();
        if !listed.is_empty() {
            line.push(' ');
            line.push_str(&listed.join(", "));
        }
    }
    line
}

/// The error chain on one line, `outer: inner: …`, leaving out a cause whose text the
/// line already holds (error types that print their source, as `thiserror`'s
/// `{path}: {source}` idiom does, would otherwise repeat it).
fn one_line(err: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in err.chain() {
        let text = cause.to_string();
        if line.contains(&text) {
            continue;
        }
        if !line.is_empty() {
            line.push_str(": ");
        }
        line.push_str(&text);
    }
    line
}
