//! The `gpu-reflect` command line: parsing, logging and errors here; each command in `cli/`.

mod cli;

use anyhow::Result;
use cli::{Cli, Command};
use gpu_reflect::gpu::AdapterChoice;

fn main() -> std::process::ExitCode {
    large_allocations_returned();
    // Before any thread starts: the environment is changed only here and in tests.
    gpu_reflect::gpu::context::headless_device_select();
    match run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) if matches!(e.downcast_ref(), Some(gpu_reflect::Error::Interrupted)) => {
            eprintln!("error: interrupted; nothing was written as complete");
            std::process::ExitCode::from(130)
        }
        Err(e) if matches!(e.downcast_ref(), Some(gpu_reflect::Error::Refused(_))) => {
            eprintln!("error: {}", error_line(&e));
            std::process::ExitCode::from(2)
        }
        Err(e) => {
            eprintln!("error: {}", error_line(&e));
            std::process::ExitCode::FAILURE
        }
    }
}

/// Allocations of 1 MiB and more are mapped on their own and given back to the system when
/// freed. glibc's default threshold grows with every large block freed (up to 32 MiB), after
/// which blocks of that size come from the heap and stay resident when freed: a stage's
/// temporaries (per-shot samples, ray batches) then still counted in the next stage's peak.
fn large_allocations_returned() {
    #[cfg(all(unix, target_env = "gnu"))]
    // SAFETY: before any thread starts; M_MMAP_THRESHOLD takes a byte count.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 1 << 20);
    }
}

/// Parses the command line. Every flag that takes a value also takes a negative number, so that
/// `--iterations -3` is refused as a bad value of `--iterations`, naming the flag, instead of as
/// an unexpected argument.
fn parse_cli() -> Cli {
    use clap::{CommandFactory, FromArgMatches};
    let negative = |a: clap::Arg| {
        let takes = a.get_long().is_some() && a.get_action().takes_values();
        a.allow_negative_numbers(takes)
    };
    let command = Cli::command().mut_args(negative).mut_subcommands(move |c| c.mut_args(negative));
    let args = cli::rewrite_deprecated(std::env::args_os().collect());
    Cli::from_arg_matches(&command.get_matches_from(args)).unwrap_or_else(|e| e.exit())
}

/// Our warnings and errors as `warning: …` and `error: …` lines, like the tool's own messages;
/// diagnostics (`-v`) with their level and module.
fn init_logging(level: &str) {
    use std::io::Write;
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or(level))
        .format(|buf, record| match record.level() {
            log::Level::Warn => writeln!(buf, "warning: {}", record.args()),
            log::Level::Error => writeln!(buf, "error: {}", record.args()),
            level => writeln!(buf, "[{level} {}] {}", record.target(), record.args()),
        })
        .init();
}

/// The error and its causes in one line, leaving out a cause whose text the line already holds
/// (`Error::Io` shows its I/O error itself).
fn error_line(e: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if !line.contains(&text) {
            if !line.is_empty() {
                line.push_str(": ");
            }
            line.push_str(&text);
        }
    }
    line
}

fn run() -> Result<()> {
    let cli = parse_cli();
    let level = match (cli.quiet, cli.verbose) {
        (true, _) => "error",
        (false, 0) => "warn",
        (false, 1) => "info",
        _ => "debug",
    };
    init_logging(level);
    gpu_reflect::util::progress::set_quiet(cli.quiet);
    gpu_reflect::util::cancel::install_handler();
    gpu_reflect::util::memory::set_cap(cli.max_host_mib.map(|m| m << 20));
    let choice =
        AdapterChoice { name: cli.adapter.clone(), max_device_bytes: cli.max_device_mib.map(|m| m << 20) };
    match cli.command {
        Command::Info(args) => cli::info::run(args, &choice),
        Command::Completions { shell } => {
            use clap::CommandFactory;
            let mut script = Vec::new();
            clap_complete::generate(shell, &mut Cli::command(), "gpu-reflect", &mut script);
            cli::write_stdout_bytes(&script, false)
        }
        Command::Render(args) => cli::render::run(args, &choice),
        Command::Demo(args) => cli::demo::run(args, &choice),
        Command::Reproduce(args) => cli::reproduce::run(args, &choice),
        Command::Import(args) => cli::import::run(args),
        Command::Unwrap(args) => cli::unwrap::run(args),
        Command::Simplify(args) => cli::simplify::run(args),
        Command::Synth(args) => cli::synth::run(args),
        Command::Plan(args) => cli::plan::run(args, &choice),
        Command::Estimate(args) => cli::estimate::run(args, &choice),
        Command::Compare(args) => cli::compare::run(args, &choice),
        Command::Export(args) => cli::export::run(args),
        Command::Bench(args) => cli::bench::run(args, &choice),
    }
}
