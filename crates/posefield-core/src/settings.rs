//! Settings that describe themselves: each settings struct is written once, with every field's
//! default, unit and one-line meaning, and front ends (the Python bindings, the command line, the
//! documentation) derive their keywords, flags and help from [`SettingInfo`].

use serde::de::DeserializeOwned;
use serde::Serialize;

use crate::error::{list_choices, Error, Result};

/// One setting as front ends show it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SettingInfo {
    /// Field name (keyword argument, and `--kebab-case` flag).
    pub name: &'static str,
    /// Unit (`cm`, `deg/s`, `s`, ...), empty for a count or a choice.
    pub unit: &'static str,
    /// What it means, one line.
    pub doc: &'static str,
}

/// A settings struct: serde, a default, a field table and range checks.
pub trait Settings: Serialize + DeserializeOwned + Default {
    /// What they set, for messages: "solver", "build".
    const KIND: &'static str;
    /// Every field, in declaration order.
    const FIELDS: &'static [SettingInfo];

    /// Checks every range; the message names the setting.
    fn validate(&self) -> Result<()>;

    /// The defaults merged with `given` (a JSON object of field name to value): unknown names
    /// are rejected with the list of valid ones, then the result is validated.
    fn merged(given: &serde_json::Map<String, serde_json::Value>) -> Result<Self> {
        Self::merged_onto(&Self::default(), given)
    }

    /// `base` merged with `given`, as [`Settings::merged`] merges the defaults.
    fn merged_onto(
        base: &Self,
        given: &serde_json::Map<String, serde_json::Value>,
    ) -> Result<Self> {
        let mut value = serde_json::to_value(base).map_err(invalid)?;
        for (key, v) in given {
            if !Self::FIELDS.iter().any(|f| f.name == key) {
                return Err(Error::invalid(format!(
                    "unknown {} setting '{key}'; settings are: {}",
                    Self::KIND,
                    list_choices(Self::FIELDS.iter().map(|f| f.name))
                )));
            }
            value[key] = v.clone();
        }
        let settings: Self = serde_json::from_value(value)
            .map_err(|e| Error::invalid(format!("bad {} setting: {e}", Self::KIND)))?;
        settings.validate()?;
        Ok(settings)
    }

    /// Each field's default as JSON, in declaration order.
    fn defaults() -> Vec<(SettingInfo, serde_json::Value)> {
        let value = serde_json::to_value(Self::default()).unwrap_or_default();
        Self::FIELDS
            .iter()
            .map(|f| (*f, value.get(f.name).cloned().unwrap_or_default()))
            .collect()
    }
}

fn invalid(e: serde_json::Error) -> Error {
    Error::invalid(e.to_string())
}

/// Declares a settings struct once: per field its type, default, unit and meaning. Generates
/// the struct (documented fields), `Default` and the [`SettingInfo`] table (`FIELDS`).
macro_rules! define_settings {
    (
        $(#[$meta:meta])*
        pub struct $name:ident {
            $( $field:ident : $ty:ty = $default:expr, $unit:literal, $doc:literal; )*
        }
    ) => {
        $(#[$meta])*
        pub struct $name {
            $( #[doc = $doc] pub $field: $ty, )*
        }

        impl Default for $name {
            fn default() -> Self {
                $name { $( $field: $default, )* }
            }
        }

        impl $name {
            /// Every field, in declaration order.
            pub const INFO: &'static [$crate::settings::SettingInfo] = &[
                $( $crate::settings::SettingInfo {
                    name: stringify!($field),
                    unit: $unit,
                    doc: $doc,
                }, )*
            ];
        }
    };
}

pub(crate) use define_settings;

/// Checks that each named value is finite and positive.
pub(crate) fn check_positive(values: &[(&str, f64)]) -> Result<()> {
    check_range(values, "a positive number", |v| v > 0.0)
}

/// Checks that each named value is finite and `accept`s it (`what` says what is expected).
pub(crate) fn check_range(
    values: &[(&str, f64)],
    what: &str,
    accept: impl Fn(f64) -> bool,
) -> Result<()> {
    for &(name, v) in values {
        if !(v.is_finite() && accept(v)) {
            return Err(Error::invalid(format!(
                "setting {name} must be {what}, got {v}"
            )));
        }
    }
    Ok(())
}
