//! The command's one writer to its standard streams.
//!
//! Every line the command prints (summaries on stdout, progress and messages on stderr) goes
//! through [`line()`] (by the macros `outln!` and `errln!`),
//! so that an unwritable stream never ends in a panic:
//!
//! - a **closed pipe** (`EPIPE`, as in `rhoplan run | head -1`) is not an error: the stream
//!   goes quiet for the rest of the command, which finishes its work and ends with its own
//!   exit code (0 on success), as ripgrep does. The command's results are its files, so it
//!   does not stop half-way because nobody reads its summary;
//! - **any other failed write** (`/dev/full`, a disk full, an I/O error) is a failure:
//!   the command stops with exit 1 and one line `error: cannot write to standard output: …`
//!   on stderr (when stderr itself is still writable).
//!
//! `print!`, `println!`, `eprint!` and `eprintln!` are denied by clippy in this crate
//! (`clippy::print_stdout`, `clippy::print_stderr` in `main.rs`): they panic on a failed write.

use std::fmt;
use std::io::{self, Write};
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::anyhow;

use crate::error::{CliError, CliResult};

/// A standard stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stream {
    /// Standard output: summaries and verdicts.
    Out,
    /// Standard error: progress and error messages.
    Err,
}

impl Stream {
    fn name(self) -> &'static str {
        match self {
            Stream::Out => "standard output",
            Stream::Err => "standard error",
        }
    }

    fn closed(self) -> &'static AtomicBool {
        static OUT: AtomicBool = AtomicBool::new(false);
        static ERR: AtomicBool = AtomicBool::new(false);
        match self {
            Stream::Out => &OUT,
            Stream::Err => &ERR,
        }
    }

    /// Whether a closed pipe made this stream quiet.
    pub fn is_closed(self) -> bool {
        self.closed().load(Ordering::SeqCst)
    }
}

/// What one failed write means: `Ok` for a closed pipe (the stream is quiet from now on),
/// a failure (exit 1) otherwise.
pub fn outcome(stream: Stream, result: io::Result<()>) -> CliResult {
    match result {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == io::ErrorKind::BrokenPipe => {
            stream.closed().store(true, Ordering::SeqCst);
            Ok(())
        }
        Err(e) => Err(CliError::failure(anyhow!(
            "cannot write to {}: {e}",
            stream.name()
        ))),
    }
}

/// Write `args` and a newline to `stream` as one write, flushed.
pub fn line(stream: Stream, args: fmt::Arguments<'_>) -> CliResult {
    if stream.is_closed() {
        return Ok(());
    }
    let mut text = args.to_string();
    text.push('\n');
    let result = match stream {
        Stream::Out => {
            let mut out = io::stdout().lock();
            out.write_all(text.as_bytes()).and_then(|()| out.flush())
        }
        Stream::Err => {
            let mut err = io::stderr().lock();
            err.write_all(text.as_bytes()).and_then(|()| err.flush())
        }
    };
    outcome(stream, result)
}

/// Print the command's error as `error: …` on stderr, as well as stderr allows: its exit
/// code stays the error's.
pub fn report(e: &CliError) {
    // Nothing is left to tell a failed write of the error message to.
    let _ = line(Stream::Err, format_args!("error: {e}"));
}

/// Print clap's message (help, version, or a usage error) and give the exit code: clap's
/// own; 1 when the help or version cannot be written to stdout (a closed pipe ends quietly).
/// A usage error keeps its code 2 when stderr cannot show it, as [`report`] does.
pub fn clap_message(e: &clap::Error) -> u8 {
    let stream = if e.use_stderr() {
        Stream::Err
    } else {
        Stream::Out
    };
    let printed = e.print().and_then(|()| match stream {
        Stream::Out => io::stdout().flush(),
        Stream::Err => io::stderr().flush(),
    });
    let code = u8::try_from(e.exit_code()).unwrap_or(2);
    match outcome(stream, printed) {
        Ok(()) => code,
        Err(_) if stream == Stream::Err => code,
        Err(failure) => {
            report(&failure);
            failure.code
        }
    }
}

/// The style of the command's progress bars: `template` (indicatif's) with its `{rate}` written
/// as `N unit/s`, the bar drawn with `=>`.
pub fn bar_style(template: &str, unit: &'static str) -> indicatif::ProgressStyle {
    indicatif::ProgressStyle::with_template(template)
        .map(|s| {
            s.progress_chars("=> ").with_key(
                "rate",
                move |state: &indicatif::ProgressState, w: &mut dyn fmt::Write| {
                    let _ = write!(w, "{:.0} {unit}/s", state.per_sec());
                },
            )
        })
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
}

/// `println!` through [`line()`]: evaluates to a [`CliResult`].
macro_rules! outln {
    ($($arg:tt)*) => {
        $crate::output::line($crate::output::Stream::Out, format_args!($($arg)*))
    };
}

/// `eprintln!` through [`line()`]: evaluates to a [`CliResult`].
macro_rules! errln {
    ($($arg:tt)*) => {
        $crate::output::line($crate::output::Stream::Err, format_args!($($arg)*))
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_closed_pipe_is_quiet_and_other_failures_are_exit_1() {
        let full = io::Error::from_raw_os_error(28);
        let e = outcome(Stream::Out, Err(full)).unwrap_err();
        assert_eq!(e.code, 1);
        assert!(
            e.to_string()
                .starts_with("cannot write to standard output: "),
            "{e}"
        );
        assert!(!Stream::Out.is_closed());
        let pipe = io::Error::from(io::ErrorKind::BrokenPipe);
        assert!(outcome(Stream::Err, Err(pipe)).is_ok());
        assert!(Stream::Err.is_closed());
        // Quiet from now on: the line is not even tried.
        assert!(line(Stream::Err, format_args!("dropped")).is_ok());
    }
}
