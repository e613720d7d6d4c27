//! Standard output. A closed pipe (`terrawatt simulate … | head`) ends the program quietly with
//! exit code 0, as ripgrep and most Unix tools do; any other write error (a full disk behind
//! `> /dev/full`) is an error naming standard output.

use std::io::Write;

use anyhow::Result;

/// Standard output was closed by the reader: not a failure of the command.
#[derive(Debug)]
pub struct ClosedPipe;

impl std::fmt::Display for ClosedPipe {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("standard output was closed")
    }
}

impl std::error::Error for ClosedPipe {}

/// Writes `text` to standard output and flushes it.
pub fn print(text: &str) -> Result<()> {
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Err(ClosedPipe.into()),
        Err(e) => anyhow::bail!("cannot write to standard output: {}", terrawatt_outputs::io_message(&e)),
    }
}

/// Writes `text` and a newline to standard output.
pub fn println(text: &str) -> Result<()> {
    print(&format!("{text}\n"))
}
