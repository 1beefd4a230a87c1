//! Parameter files (`--params FILE.toml`): every table and key is optional,
//! missing values take the dissertation's defaults, unknown keys are an error
//! that names the key.

use std::path::Path;

use delta_core::Geometry;
use serde::Deserialize;

/// Everything a `--params` file may override.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Params {
    /// `[geometry]`: base_side_m, platform_side_m, lower_arm_m, rod_m, rod_spacing_m.
    #[serde(default)]
    pub geometry: Geometry<f64>,
}

impl Params {
    /// Parses TOML text and validates the values.
    pub fn from_toml(text: &str) -> Result<Self, String> {
        let p: Params = toml::from_str(text).map_err(|e| {
            // toml's message spans several lines (with a source excerpt); keep it on one.
            let msg = e.message().trim().to_string();
            match e.span() {
                Some(span) => {
                    let line = text[..span.start.min(text.len())].lines().count().max(1);
                    format!("{msg} (line {line})")
                }
                None => msg,
            }
        })?;
        p.geometry.validate().map_err(|e| e.to_string())?;
        Ok(p)
    }

    /// Loads `path`, or the defaults when `path` is `None`.
    pub fn load(path: Option<&Path>) -> Result<Self, String> {
        match path {
            None => Ok(Self::default()),
            Some(p) => {
                let text =
                    std::fs::read_to_string(p).map_err(|e| format!("cannot read {}: {e}", p.display()))?;
                Self::from_toml(&text).map_err(|e| format!("{}: {e}", p.display()))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_file_gives_defaults() {
        let p = Params::from_toml("").unwrap();
        assert_eq!(p.geometry, Geometry::default());
    }

    #[test]
    fn partial_geometry_overrides_only_named_keys() {
        let p = Params::from_toml("[geometry]\nrod_m = 0.09\n").unwrap();
        assert_eq!(p.geometry.rod_m, 0.09);
        assert_eq!(p.geometry.lower_arm_m, 0.063);
    }

    #[test]
    fn unknown_key_is_named() {
        let e = Params::from_toml("[geometry]\nrod_length = 0.09\n").unwrap_err();
        assert!(e.contains("rod_length"), "{e}");
        let e = Params::from_toml("[geometri]\n").unwrap_err();
        assert!(e.contains("geometri"), "{e}");
    }

    #[test]
    fn invalid_values_are_rejected() {
        let e = Params::from_toml("[geometry]\nrod_m = -0.09\n").unwrap_err();
        assert!(e.contains("rod_m"), "{e}");
    }
}
