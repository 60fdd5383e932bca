//! The binary's [`Watcher`]: the run's log on stderr (through `say!`, so names are escaped and a
//! closed pipe ends the log, never the run), with a progress bar on a terminal and a line per
//! trial otherwise.

use legspring::watch::{Level, Watcher};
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
            Some(b) => b.suspend(|| legspring::say_line(&text)),
            None => legspring::say_line(&text),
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
                b.set_message(legspring::terminal_text(line).into_owned());
            }
            None => legspring::say_line(&format!("[{done}/{total}] {line}")),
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
