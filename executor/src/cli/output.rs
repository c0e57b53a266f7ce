//! Standard output that ends quietly when the reader goes away (`executor summary LOG | head`).

use std::io::Write;

use super::CliError;

/// Writes `text` to standard output. A closed pipe is not an error (the reader saw enough).
pub fn print_stdout(text: &str) -> Result<(), CliError> {
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        Err(e) => Err(CliError::Other(format!("standard output: {e}"))),
    }
}
