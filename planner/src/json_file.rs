//! Reading JSON input files: parse errors name the file, line, column and JSON path of the field.

use std::path::Path;

use serde::de::DeserializeOwned;

use crate::error::Error;

/// Parses `text` as a `T`; `file` is only used in messages.
pub fn parse_json<T: DeserializeOwned>(text: &str, file: &Path) -> Result<T, Error> {
    let mut de = serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let field = e.path().to_string();
        let inner = e.into_inner();
        Error::Parse {
            file: file.to_owned(),
            field,
            line: inner.line(),
            column: inner.column(),
            problem: strip_position(&inner.to_string()),
        }
    })
}

/// Reads a whole text file, naming it when it cannot be read.
pub fn read_text(path: &Path) -> Result<String, Error> {
    std::fs::read_to_string(path).map_err(|source| Error::Read {
        file: path.to_owned(),
        source,
    })
}

/// serde_json appends " at line L column C"; we print the position in front instead.
fn strip_position(message: &str) -> String {
    match message.rfind(" at line ") {
        Some(i) => message[..i].to_owned(),
        None => message.to_owned(),
    }
}
