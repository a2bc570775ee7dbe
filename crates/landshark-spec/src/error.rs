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
        let mut reason = plain_types(e.message().trim());
        let at_line = line.and_then(|l| text.lines().nth(l - 1));
        // The key the error points into, when serde's message does not name
        // it (`cycles = [1]` is "invalid type: sequence, expected a number").
        let key = at_line.and_then(|t| key_before(t, column.unwrap_or(usize::MAX)));
        if let Some(hint) = list_hint(&reason, key) {
            reason.push_str(&hint);
        }
        let named = |k: &str| reason.contains(&format!("`{k}`"));
        let message = match (line, column, key) {
            (Some(l), Some(c), Some(k)) if !k.starts_with('[') && !named(k) => {
                format!("line {l}, column {c}, `{k}`: {reason}")
            }
            (Some(l), Some(c), _) => format!("line {l}, column {c}: {reason}"),
            _ => reason,
        };
        SpecError::Toml {
            message,
            line,
            column,
        }
    }
}

/// serde's names of Rust types, in the words of a spec: "expected u32" is
/// "expected a whole number >= 0".
fn plain_types(reason: &str) -> String {
    let mut r = reason.to_string();
    for (rust, plain) in [
        ("expected u32", "expected a whole number >= 0"),
        ("expected u64", "expected a whole number >= 0"),
        ("expected usize", "expected a whole number >= 0"),
        ("expected i64", "expected a whole number"),
        ("expected f64", "expected a number"),
    ] {
        r = r.replace(rust, plain);
    }
    r
}

/// The last `key =` of `line` before `column` (from 1): the key whose
/// value the error points into, or the line's table header.
fn key_before(line: &str, column: usize) -> Option<&str> {
    let upto = line
        .char_indices()
        .nth(column.saturating_sub(1))
        .map_or(line, |(i, _)| &line[..i]);
    let upto = upto.split('#').next().unwrap_or(upto);
    if let Some(pos) = upto.rfind('=') {
        let head = upto[..pos].trim_end();
        let start = head
            .rfind(|c: char| !(c.is_ascii_alphanumeric() || c == '_' || c == '-'))
            .map_or(0, |i| i + 1);
        let key = &head[start..];
        return (!key.is_empty()).then_some(key);
    }
    let t = line.trim();
    if t.starts_with('[') {
        return Some(t);
    }
    // The error points at a key itself (`duplicate key`).
    let key = line[upto.len()..].split('=').next()?.trim();
    (line.contains('=') && is_bare_key(key)).then_some(key)
}

/// A TOML bare key: letters, digits, `_` and `-`.
fn is_bare_key(k: &str) -> bool {
    !k.is_empty()
        && k.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

/// What to do when one value, or one table, stands where a list is due
/// (`amplitude = 0.5`; a sweep spec's `[gait]` given to `simulate`, which
/// takes `[[gait]]` segments). `line` is the key the error points into
/// ([`key_before`]), or the line's table header.
fn list_hint(reason: &str, line: Option<&str>) -> Option<String> {
    if !reason.contains("expected a sequence") {
        return None;
    }
    let line = line.unwrap_or("").trim();
    if reason.contains("invalid type: map") {
        if let Some(rest) = line.strip_prefix("[[") {
            // `[[gait]]` segments where one table of lists is due.
            let name = rest.split("]]").next()?.trim();
            return Some(format!(
                "; [[{name}]] is a list of tables where one [{name}] table of lists is due: \
                 is this a simulate spec (its gait segments as [[{name}]], and [sim])? It goes to \
                 `landshark simulate`"
            ));
        }
        let name = line.strip_prefix('[')?.split(']').next()?.trim();
        return Some(format!(
            "; [{name}] is one table where a list of them is due: a simulate spec writes each \
             of its segments as [[{name}]] (a sweep spec, with one [gait] and a [grid], goes to \
             `landshark sweep`)"
        ));
    }
    let key = Some(line).filter(|k| is_bare_key(k))?;
    Some(format!(
        "; `{key}` takes a list: put its values in brackets, e.g. {key} = [0.5]"
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The three ways a list goes missing, each with its own advice; other
    /// errors get none.
    #[test]
    fn a_missing_list_gets_the_advice_that_fits() {
        let scalar = list_hint(
            "invalid type: floating point `0.5`, expected a sequence",
            key_before("amplitude = 0.5   # rad", 13),
        )
        .unwrap();
        assert!(scalar.contains("e.g. amplitude = [0.5]"), "{scalar}");
        let table = list_hint("invalid type: map, expected a sequence", Some("[gait]")).unwrap();
        assert!(
            table.contains("[[gait]]") && table.contains("landshark sweep"),
            "{table}"
        );
        let segments = list_hint(
            "invalid type: map, expected a sequence",
            Some("[[gait]]              # phi(t) = offset + amplitude sin(omega t + phase)"),
        )
        .unwrap();
        assert!(
            segments.contains("landshark simulate") && !segments.contains("[[[gait]]"),
            "{segments}"
        );
        assert_eq!(list_hint("missing field `name`", Some("x")), None);
        assert_eq!(
            list_hint(
                "invalid type: string \"a\", expected a sequence",
                Some("[a b] = 1")
            ),
            None
        );
    }
}
