//! Importers of instrument descriptions written for other programs.
//!
//! [`parse_taspaths`] / [`import_file`] read a TAS-Paths `.taspaths` file into
//! [`InstrumentParams`], and [`to_toml`] writes those as our TOML instrument file.
//!
//! Mapping (see `taspaths.rs` for the details):
//! - the monochromator, sample and analyser axes become tables `monochromator`, `sample`,
//!   `analyser` (`pos` → `pos_m`, `angle_in` → `angle_in_deg`); `angle_internal` and
//!   `angle_out` are the current pose of a1/a3/a5 and a2/a4/a6 (motor names `a1`..`a6`),
//!   overridden by `<configuration><tas>` `thM`/`2thM`, ... when present; their limits and
//!   speeds (the unitless TAS-Paths ratio, read as deg/s) become the axes';
//! - `geometry_in|internal|out` primitives become bodies on `<table>.in|internal|out`
//!   (named by their `id`, else e.g. `mono internal cylinder 1`); every wall primitive is an
//!   obstacle (named by its `id`, else its wall's `id`); names are made unique with ` #2`, ...;
//! - boxes run from `pos1` to `pos2` (length), `depth` wide, `height` high, standing on the
//!   mid-point's z; a box whose `pos1` and `pos2` coincide in the floor plane is rejected with
//!   an error (its long axis, and so its footprint, is undefined);
//! - the pairs TAS-Paths never tests become `allowed_contacts`, so verdicts agree
//!   (`contacts.rs`);
//! - senses come from `sense_mono/sample/ana` (1 → +1, 0 → −1; default +1, −1, +1), the
//!   kinematics from `dM`, `dA`, the lattice, the plane and `kf_fixed` with `kf`/`ki`, and the
//!   configuration-space settings follow TAS-Paths' GUI (1° × 0.5° grid, a3 = a4/2, 5° clearance).

mod arith;
mod contacts;
mod expr;
pub mod mesh;
mod taspaths;
#[cfg(test)]
mod tests;
mod values;
mod xml;

use std::fmt;
use std::path::{Path, PathBuf};

use crate::model::params::InstrumentParams;

pub use taspaths::{parse_taspaths, TASPATHS_IDENT};

/// An import failure: a message, and where known the element path below the root
/// (e.g. `instrument_space/walls/wall[obstacle 1]/geometry/box/pos1`), the line and the file.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{}", render(self))]
pub struct ImportError {
    pub message: String,
    pub element: Option<String>,
    /// 1-based line of the element's start tag (or of the XML error).
    pub line: Option<usize>,
    pub file: Option<PathBuf>,
}

impl ImportError {
    pub fn new(message: impl Into<String>) -> Self {
        ImportError {
            message: message.into(),
            element: None,
            line: None,
            file: None,
        }
    }

    pub(crate) fn at(message: impl Into<String>, element: &str, line: usize) -> Self {
        ImportError {
            message: message.into(),
            element: (!element.is_empty()).then(|| element.to_string()),
            line: Some(line),
            file: None,
        }
    }

    fn in_file(mut self, file: &Path) -> Self {
        self.file = Some(file.to_path_buf());
        self
    }
}

fn render(e: &ImportError) -> String {
    struct R<'a>(&'a ImportError);
    impl fmt::Display for R<'_> {
        fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            let e = self.0;
            if let Some(file) = &e.file {
                write!(f, "{}", file.display())?;
                if let Some(l) = e.line {
                    write!(f, ":{l}")?;
                }
                f.write_str(": ")?;
            } else if let Some(l) = e.line {
                write!(f, "line {l}: ")?;
            }
            if let Some(el) = &e.element {
                write!(f, "<{el}>: ")?;
            }
            f.write_str(&e.message)
        }
    }
    R(e).to_string()
}

/// Reads a TAS-Paths file. The instrument is named after the file (its stem).
pub fn import_file(path: &Path) -> Result<InstrumentParams, ImportError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| ImportError::new(format!("cannot read the file: {e}")).in_file(path))?;
    let file = path.file_name().and_then(|s| s.to_str());
    let mut p = taspaths::parse_named(&text, file).map_err(|e| e.in_file(path))?;
    if let Some(stem) = path.file_stem().and_then(|s| s.to_str()) {
        if !stem.trim().is_empty() {
            p.instrument.name = stem.trim().to_string();
        }
    }
    Ok(p)
}

/// Our TOML instrument file for `p`, with a header saying it was imported and the units.
/// `toml::from_str::<InstrumentParams>` on the result gives `p` back.
pub fn to_toml(p: &InstrumentParams) -> String {
    // The allowed contacts go first, one pair a line (a root key must precede the tables).
    let mut rest = p.clone();
    let contacts = std::mem::take(&mut rest.allowed_contacts);
    let body = toml::to_string(&rest).expect("instrument parameters serialise to TOML");
    let mut out = String::new();
    out.push_str("# tasguard instrument file, imported from a TAS-Paths (.taspaths) file.\n");
    if let Some(d) = &p.instrument.description {
        out.push_str(&format!("# {}\n", d.replace('\n', " ")));
    }
    out.push_str(
        "# Units are in the key names: _m metres, _deg degrees, _deg_per_s degrees per second\n\
         # (speeds are TAS-Paths' unitless ratios, read as deg/s: set the real ones).\n\
         # Angles are motor angles; rotations are about +z, counter-clockwise positive.\n\n",
    );
    if !contacts.is_empty() {
        out.push_str(
            "# The pairs TAS-Paths never tests (same axis, wall against wall, neighbours joined\n\
             # by design), so that verdicts agree with it.\n\
             allowed_contacts = [\n",
        );
        for [a, b] in &contacts {
            let q = |s: &str| toml::Value::String(s.to_string()).to_string();
            out.push_str(&format!("    [{}, {}],\n", q(a), q(b)));
        }
        out.push_str("]\n\n");
    }
    out.push_str(&body);
    out
}
