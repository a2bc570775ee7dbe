//! Turning errors into one readable paragraph and an exit status.
//!
//! Status 2 means the input was at fault (spec, arguments, an existing
//! output file): fix it and run again. Status 1 means the computation or
//! the file system failed.

use std::process::ExitCode;

/// An error the user can fix by changing the input.
#[derive(Debug)]
pub struct InputError(pub String);

impl std::fmt::Display for InputError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for InputError {}

pub fn input(msg: impl Into<String>) -> anyhow::Error {
    anyhow::Error::new(InputError(msg.into()))
}

fn is_input_error(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.is::<InputError>()
            || c.is::<landshark_spec::SpecError>()
            || matches!(
                c.downcast_ref::<landshark_store::StoreError>(),
                Some(landshark_store::StoreError::Exists { .. })
            )
    })
}

pub fn report(e: &anyhow::Error) -> ExitCode {
    let mut msg = format!("error: {e}");
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        if !msg.contains(&c) {
            msg.push_str(&format!(": {c}"));
        }
    }
    eprintln!("{msg}");
    if is_input_error(e) {
        ExitCode::from(2)
    } else {
        ExitCode::from(1)
    }
}
