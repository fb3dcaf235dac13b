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
    /// The values it accepts.
    pub range: Range,
}

/// The values a numeric setting accepts (checked by [`Settings::validate`]; front ends show
/// [`Range::describe`]). Settings with rules of their own (counts, lists) check them by hand.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Range {
    /// Any value of its type (or checked by hand).
    Any,
    /// A finite number.
    Finite,
    /// A finite number above 0.
    Positive,
    /// 0 or a finite number above it.
    NonNegative,
    /// In (0, 1].
    Share,
    /// In [0, 1].
    Fraction,
    /// In [0, 10]: a weight relative to the effectors'.
    Weight,
}

impl Range {
    /// What the range accepts, as messages and help say it ("" for [`Range::Any`]).
    pub const fn describe(self) -> &'static str {
        match self {
            Range::Any => "",
            Range::Finite => "finite",
            Range::Positive => "a positive number",
            Range::NonNegative => "0 or more",
            Range::Share => "in (0, 1]",
            Range::Fraction => "in [0, 1]",
            Range::Weight => "in [0, 10]",
        }
    }

    fn accepts(self, v: f64) -> bool {
        v.is_finite()
            && match self {
                Range::Any | Range::Finite => true,
                Range::Positive => v > 0.0,
                Range::NonNegative => v >= 0.0,
                Range::Share => v > 0.0 && v <= 1.0,
                Range::Fraction => (0.0..=1.0).contains(&v),
                Range::Weight => (0.0..=10.0).contains(&v),
            }
    }

    /// Checks setting `name`'s value `v`; the message names the setting.
    pub(crate) fn check(self, name: &str, v: f64) -> Result<()> {
        if self.accepts(v) {
            return Ok(());
        }
        Err(Error::invalid(format!(
            "setting {name} must be {}, got {v}",
            self.describe()
        )))
    }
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

/// `a` followed by `b`, for a settings table made of two (`N` their lengths' sum).
pub(crate) const fn concat<const N: usize>(
    a: &[SettingInfo],
    b: &[SettingInfo],
) -> [SettingInfo; N] {
    let blank = SettingInfo {
        name: "",
        unit: "",
        doc: "",
        range: Range::Any,
    };
    let mut out = [blank; N];
    let mut k = 0;
    while k < N {
        out[k] = if k < a.len() { a[k] } else { b[k - a.len()] };
        k += 1;
    }
    out
}

fn invalid(e: serde_json::Error) -> Error {
    Error::invalid(e.to_string())
}

/// Declares a settings struct once: per field its meaning (one `///` line), type, default, unit
/// and, for a number checked by its range alone, that [`Range`]. Generates the struct
/// (documented fields), `Default`, the [`SettingInfo`] table (`INFO`) and `check_ranges`.
macro_rules! define_settings {
    (@range) => { $crate::settings::Range::Any };
    (@range $range:ident) => { $crate::settings::Range::$range };
    (
        $(#[$meta:meta])*
        pub struct $name:ident {
            $(
                #[doc = $doc:literal]
                $field:ident : $ty:ty = $default:expr, $unit:literal $(, $range:ident)?;
            )*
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
                    doc: $doc.trim_ascii_start(),
                    range: define_settings!(@range $($range)?),
                }, )*
            ];

            /// Checks every field that has a [`Range`](crate::settings::Range), in declaration
            /// order.
            fn check_ranges(&self) -> $crate::error::Result<()> {
                $( $( $crate::settings::Range::$range.check(stringify!($field), self.$field as f64)?; )? )*
                Ok(())
            }
        }
    };
}

pub(crate) use define_settings;
