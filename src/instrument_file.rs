//! Reading instrument files: TOML (ours) or TAS-Paths XML, with errors that name the file,
//! the line and the key.

use std::fmt;
use std::path::Path;

use toml::de::{DeTable, DeValue};

use crate::model::{FieldPath, Instrument, InstrumentParams, ModelError, Segment};

/// The default instrument, embedded in the binary.
pub const DEFAULT_INSTRUMENT_TOML: &str = include_str!("../config/default-instrument.toml");
/// File name reported in errors about the embedded default.
pub const DEFAULT_INSTRUMENT_NAME: &str = "<embedded default-instrument.toml>";

/// A bad configuration file: where and what.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub struct ConfigError {
    pub file: String,
    pub line: Option<usize>,
    pub key: Option<String>,
    pub message: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
        }
        if let Some(k) = &self.key {
            write!(f, ": key '{k}'")?;
        }
        write!(f, ": {}", self.message)
    }
}

fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())]
        .bytes()
        .filter(|b| *b == b'\n')
        .count()
        + 1
}

/// The key written on a line (`key = ...` or `[table]`), for errors serde reports by span.
fn key_on_line(text: &str, line: usize) -> Option<String> {
    let l = text.lines().nth(line.checked_sub(1)?)?.trim();
    if let Some(rest) = l.strip_prefix('[') {
        return Some(
            rest.trim_matches(|c| c == '[' || c == ']')
                .trim()
                .to_string(),
        );
    }
    let (k, _) = l.split_once('=')?;
    Some(k.trim().trim_matches('"').to_string())
}

/// Line of the deepest existing element of a key path (`bodies[3].cylinder.radius_m`).
pub fn line_of_key(text: &str, path: &FieldPath) -> Option<usize> {
    let doc = DeTable::parse(text).ok()?;
    let mut span = None;
    let mut value: Option<&DeValue> = None;
    let mut table: Option<&DeTable> = Some(doc.get_ref());
    for seg in path.segments() {
        let k = match seg {
            Segment::Key(k) => k.as_ref(),
            Segment::Axis(a) => a.name(),
            Segment::Index(i) => {
                let Some(DeValue::Array(arr)) = value else {
                    break;
                };
                let Some(v) = arr.get(*i) else { break };
                span = Some(v.span().start);
                value = Some(v.get_ref());
                table = None;
                continue;
            }
        };
        let t = match (table, value) {
            (Some(t), _) => t,
            (None, Some(DeValue::Table(t))) => t,
            _ => break,
        };
        let Some((key, v)) = t.iter().find(|(key, _)| key.get_ref().as_ref() == k) else {
            break;
        };
        span = Some(key.span().start);
        value = Some(v.get_ref());
        table = None;
    }
    span.map(|s| line_of(text, s))
}

/// Parses our TOML instrument format. `file` is used in error messages.
pub fn parse_instrument_toml(text: &str, file: &str) -> Result<InstrumentParams, ConfigError> {
    toml::from_str::<InstrumentParams>(text).map_err(|e| {
        let line = e.span().map(|s| line_of(text, s.start));
        ConfigError {
            file: file.to_string(),
            line,
            key: line.and_then(|l| key_on_line(text, l)),
            message: e.message().trim().to_string(),
        }
    })
}

fn model_error(text: Option<&str>, file: &str, e: ModelError) -> ConfigError {
    ConfigError {
        file: file.to_string(),
        line: text.and_then(|t| line_of_key(t, &e.path)),
        key: Some(e.path.to_string()),
        message: e.message,
    }
}

/// True when the text looks like a TAS-Paths XML file.
pub fn is_taspaths(path: &Path, text: &str) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("taspaths") || e.eq_ignore_ascii_case("xml"))
        || text.trim_start().starts_with('<')
}

/// Reads instrument parameters from a file in either format.
pub fn read_params(path: &Path) -> Result<(InstrumentParams, Option<String>), ConfigError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| ConfigError {
        file: file.clone(),
        line: None,
        key: None,
        message: format!("cannot read: {e}"),
    })?;
    if is_taspaths(path, &text) {
        let p = crate::import::import_file(path).map_err(|e| ConfigError {
            file: file.clone(),
            line: e.line,
            key: e.element.clone(),
            message: e.message.clone(),
        })?;
        Ok((p, None))
    } else {
        let mut params = parse_instrument_toml(&text, &file)?;
        read_meshes(&mut params, path, &text)?;
        Ok((params, Some(text)))
    }
}

/// Reads every `mesh.file` of the bodies and obstacles, relative to the instrument file at
/// `path`, into the mesh's vertices and triangles (in metres, by its `unit`).
fn read_meshes(p: &mut InstrumentParams, path: &Path, text: &str) -> Result<(), ConfigError> {
    let dir = path.parent().unwrap_or(Path::new("."));
    for (list, bodies) in [("bodies", &mut p.bodies), ("obstacles", &mut p.obstacles)] {
        for (k, b) in bodies.iter_mut().enumerate() {
            let Some(m) = b.mesh.as_mut() else { continue };
            let Some(f) = m.file.clone() else { continue };
            let at = FieldPath::of(list).index(k).key("mesh");
            let fail = |key: &'static str, message: String| ConfigError {
                file: path.display().to_string(),
                line: line_of_key(text, &at.clone().key(key)),
                key: Some(at.clone().key(key).to_string()),
                message,
            };
            if !m.vertices_m.is_empty() || !m.triangles.is_empty() {
                return Err(fail(
                    "file",
                    "give a mesh file or vertices_m and triangles, not both".into(),
                ));
            }
            let full = dir.join(&f);
            let data = crate::import::mesh::read_mesh_file(&full, m.unit)
                .map_err(|e| fail("file", format!("{}: {e}", full.display())))?;
            m.vertices_m = crate::model::mesh::Shared::new(data.vertices_m);
            m.triangles = crate::model::mesh::Shared::new(data.triangles);
        }
    }
    Ok(())
}

/// Loads and validates an instrument: the given file, or the embedded default.
pub fn load_instrument(path: Option<&Path>) -> Result<Instrument, ConfigError> {
    let (params, text, file) = match path {
        None => (
            parse_instrument_toml(DEFAULT_INSTRUMENT_TOML, DEFAULT_INSTRUMENT_NAME)?,
            Some(DEFAULT_INSTRUMENT_TOML.to_string()),
            DEFAULT_INSTRUMENT_NAME.to_string(),
        ),
        Some(p) => {
            let (params, text) = read_params(p)?;
            (params, text, p.display().to_string())
        }
    };
    Instrument::from_params(params).map_err(|e| model_error(text.as_deref(), &file, e))
}

/// Validates TOML text into an instrument (used by tests and the API).
pub fn instrument_from_toml(text: &str, file: &str) -> Result<Instrument, ConfigError> {
    let params = parse_instrument_toml(text, file)?;
    Instrument::from_params(params).map_err(|e| model_error(Some(text), file, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_instrument_loads() {
        let inst = load_instrument(None).expect("default instrument");
        assert_eq!(inst.name(), "generic-tas");
        assert!(!inst.pairs.is_empty());
    }

    /// The 1-based line of the default instrument file that first contains `needle`.
    fn default_line_with(needle: &str) -> usize {
        let at = DEFAULT_INSTRUMENT_TOML
            .lines()
            .position(|l| l.contains(needle));
        at.expect("the default file has it") + 1
    }

    fn bad(edit: impl Fn(&str) -> String) -> ConfigError {
        let text = edit(DEFAULT_INSTRUMENT_TOML);
        instrument_from_toml(&text, "x.toml").expect_err("must fail")
    }

    #[test]
    fn bad_number_names_line_and_key() {
        let e = bad(|t| t.replacen("speed_deg_per_s = 0.5", "speed_deg_per_s = \"fast\"", 1));
        let line = default_line_with("speed_deg_per_s = 0.5");
        assert_eq!(e.line, Some(line));
        assert_eq!(e.key.as_deref(), Some("speed_deg_per_s"));
        assert!(
            e.to_string()
                .starts_with(&format!("x.toml:{line}: key 'speed_deg_per_s'")),
            "{e}"
        );
    }

    #[test]
    fn nan_speed_is_refused_with_its_key() {
        let e = bad(|t| t.replacen("speed_deg_per_s = 0.5", "speed_deg_per_s = nan", 1));
        assert_eq!(e.key.as_deref(), Some("axes.a2.speed_deg_per_s"));
        let line = default_line_with("speed_deg_per_s = 0.5");
        assert_eq!(e.line, Some(line));
    }

    #[test]
    fn unknown_key_is_named() {
        let e = bad(|t| t.replacen("sense = -1", "sense = -1\nspeeed = 3", 1));
        assert!(e.message.contains("speeed"), "{e}");
        assert_eq!(e.key.as_deref(), Some("speeed"));
    }

    #[test]
    fn missing_axis_is_named() {
        let e = bad(|t| t.replacen("[axes.a5]", "[axes_a5]", 1));
        assert!(
            e.message.contains("a5") || e.message.contains("axes_a5"),
            "{e}"
        );
        assert!(e.line.is_some());
    }

    #[test]
    fn bad_body_field_points_at_the_body() {
        let e = bad(|t| t.replacen("radius_m = 0.25", "radius_m = -0.25", 1));
        assert_eq!(e.key.as_deref(), Some("bodies[5].cylinder.radius_m"));
        let line = default_line_with("radius_m = 0.25");
        assert_eq!(e.line, Some(line));
    }
}
