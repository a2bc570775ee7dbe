use thiserror::Error;

/// A spec could not be read or is not valid.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SpecError {
    /// Malformed TOML, an unknown key or a value of the wrong type.
    #[error("{message}")]
    Toml {
        /// What is wrong, with the line and column when known.
        message: String,
        /// Line of the problem, from 1.
        line: Option<usize>,
        /// Column of the problem, from 1.
        column: Option<usize>,
    },
    /// A value that parsed but is not allowed.
    #[error("`{field}`: {message}")]
    Invalid {
        /// The table and key (`[sim] rtol`, `[grid] mass_ratio`, ...).
        field: String,
        /// What is wrong and what is allowed.
        message: String,
    },
}

impl SpecError {
    /// An invalid value of `field` (table and key, e.g. `[sim] rtol`).
    pub fn invalid(field: impl Into<String>, message: impl Into<String>) -> Self {
        SpecError::Invalid {
            field: field.into(),
            message: message.into(),
        }
    }

    pub(crate) fn from_toml(text: &str, e: &toml::de::Error) -> Self {
        let (line, column) = match e.span() {
            Some(span) => {
                let before = &text[..span.start.min(text.len())];
                let line = before.matches('\n').count() + 1;
                let column = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
                (Some(line), Some(column))
            }
            None => (None, None),
        };
        let mut reason = e.message().trim().to_string();
        if reason.contains("expected a sequence") {
            // A single value where a list is due (`amplitude = 0.5`).
            let key = line
                .and_then(|l| text.lines().nth(l - 1))
                .and_then(|t| t.split_once('='))
                .map(|(k, _)| k.trim())
                .filter(|k| !k.is_empty());
            reason.push_str(&match key {
                Some(k) => {
                    format!("; `{k}` takes a list: put its values in brackets, e.g. {k} = [0.5]")
                }
                None => "; this key takes a list: put its values in brackets, e.g. [0.5]".into(),
            });
        }
        let message = match (line, column) {
            (Some(l), Some(c)) => format!("line {l}, column {c}: {reason}"),
            _ => reason,
        };
        SpecError::Toml {
            message,
            line,
            column,
        }
    }
}
