//! Settings named on the command line: a name read as the library's own spelling of it (its
//! serde name, as config files write it), shared by the CLI and the examples.

use serde::Deserialize;

/// The `T` spelled `s`, or an error naming `what` was asked for and its `options`.
pub fn parse_enum<T: for<'de> Deserialize<'de>>(
    s: &str,
    what: &str,
    options: &str,
) -> Result<T, String> {
    T::deserialize(serde::de::value::StrDeserializer::<serde::de::value::Error>::new(s))
        .map_err(|_| format!("unknown {what} '{s}' (expected {options})"))
}
