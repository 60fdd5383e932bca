//! What the binary writes: command output on stdout (`tell!`) and the log on stderr (`say!`),
//! both escaped, and the [`Watcher`] that writes a run's log on stderr (a closed pipe ends the
//! log, never the run), with a progress bar on a terminal and a line per trial otherwise.

use pipeline::watch::{Level, Watcher};
use std::io::IsTerminal;

/// The run's log on stderr.
pub struct Terminal {
    bar: Option<indicatif::ProgressBar>,
}

impl Terminal {
    /// A progress bar when stderr is a terminal, else none.
    pub fn new() -> Terminal {
        let bar = std::io::stderr().is_terminal().then(|| {
            let b = indicatif::ProgressBar::hidden();
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:40} {pos}/{len} trials {elapsed} {msg}",
                )
                .expect("valid template"),
            );
            b
        });
        Terminal { bar }
    }
}

impl Watcher for Terminal {
    fn log(&self, level: Level, line: &str) {
        let text = match level {
            Level::Detail => format!("  {line}"),
            Level::Info => format!("legspring: {line}"),
            Level::Warning => format!("legspring: warning: {line}"),
        };
        match &self.bar {
            Some(b) => b.suspend(|| say_line(&text)),
            None => say_line(&text),
        }
    }

    fn trial_done(&self, done: usize, total: usize, line: &str, _: Level) {
        match &self.bar {
            Some(b) => {
                if b.is_hidden() {
                    b.set_draw_target(indicatif::ProgressDrawTarget::stderr());
                }
                b.set_length(total as u64);
                b.set_position(done as u64);
                b.set_message(terminal_text(line).into_owned());
            }
            None => say_line(&format!("[{done}/{total}] {line}")),
        }
    }
}

impl Drop for Terminal {
    fn drop(&mut self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

/// Text for the terminal: names in messages come from other people's folders and manifests,
/// so every unprintable character (an escape sequence, a carriage return, a bidirectional
/// override) is shown escaped ([`base::identity::printable`]).
pub fn terminal_text(s: &str) -> std::borrow::Cow<'_, str> {
    base::identity::printable(s)
}

/// Writes one message line to stderr through [`terminal_text`]: the only way the binary and the
/// run write their log (`eprintln!` is refused by clippy.toml). A closed or full stderr (`… 2>&1
/// | head`) ends the log, never the run: write errors are ignored.
#[macro_export]
macro_rules! say {
    ($($arg:tt)*) => {{
        $crate::terminal::say_line(&format!($($arg)*));
    }};
}

/// Writes text to stdout through [`terminal_text`] (a command's output: `inspect`, `settings`,
/// scripts); `tell!` adds a newline like `println!`, which clippy.toml refuses. A closed stdout
/// (`legspring inspect x | head`) ends the output quietly: write errors are ignored.
#[macro_export]
macro_rules! tell {
    ($($arg:tt)*) => {{
        $crate::terminal::tell_text(&format!("{}\n", format_args!($($arg)*)));
    }};
}

/// The text [`tell!`] writes: escaped (newlines and tabs kept), errors ignored.
pub fn tell_text(text: &str) {
    use std::io::Write;
    let _ = std::io::stdout()
        .lock()
        .write_all(terminal_text(text).as_bytes());
}

/// The line [`say!`] writes: escaped, then written to stderr with its errors ignored.
pub fn say_line(line: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr().lock(), "{}", terminal_text(line));
}
