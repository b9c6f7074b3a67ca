//! Immutable snapshots: one request uses one snapshot throughout.

use std::sync::Arc;
use std::time::SystemTime;

use sha2::{Digest, Sha256};

use crate::collision::StateChecker;
use crate::model::params::BodyParams;
use crate::model::{Instrument, InstrumentParams, ModelError};
use crate::planner::{ArmMaps, PlannerMap};

/// A finished road map and where it came from.
pub struct MapSnapshot {
    pub map: PlannerMap,
    /// Map version: increments with every successful build (the first map is 1).
    pub version: u64,
    /// The obstacle version (and etag) it was built from.
    pub obstacles_version: u64,
    pub etag: String,
    pub built_at: SystemTime,
    /// Wall time of the build, seconds.
    pub build_time_s: f64,
    /// Maps of the same plane at other values of the off-plane arm (a6 for fixed kf, a2 for
    /// fixed ki), built on demand by plan requests that need them; a bounded cache.
    pub arm_maps: ArmMaps,
}

impl std::fmt::Debug for MapSnapshot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MapSnapshot")
            .field("version", &self.version)
            .field("obstacles_version", &self.obstacles_version)
            .field("etag", &self.etag)
            .field("build_time_s", &self.build_time_s)
            .field("arm_maps", &self.arm_maps.len())
            .finish_non_exhaustive()
    }
}

/// One immutable, versioned bundle: instrument with the current obstacles, the exact checker
/// for them, and the newest finished map (which may be older than the obstacles).
#[derive(Clone)]
pub struct Snapshot {
    /// Base instrument + the current obstacles.
    pub(crate) instrument: Arc<Instrument>,
    pub(crate) checker: StateChecker,
    /// Increments with every accepted update (0 = as loaded from the file with no store).
    pub(crate) obstacles_version: u64,
    /// [`etag_of`] the obstacle list.
    pub(crate) etag: String,
    /// Newest finished road map; `None` until the first build finished.
    pub(crate) map: Option<Arc<MapSnapshot>>,
}

impl std::fmt::Debug for Snapshot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Snapshot")
            .field("obstacles_version", &self.obstacles_version)
            .field("etag", &self.etag)
            .field("obstacles", &self.obstacles().len())
            .field("map", &self.map)
            .finish_non_exhaustive()
    }
}

impl Snapshot {
    pub(crate) fn new(instrument: Instrument, obstacles_version: u64) -> Snapshot {
        let etag = etag_of(&instrument.params.obstacles);
        let instrument = Arc::new(instrument);
        Snapshot {
            checker: StateChecker::new(instrument.clone()),
            instrument,
            obstacles_version,
            etag,
            map: None,
        }
    }

    /// The base instrument with the current obstacles.
    pub fn instrument(&self) -> &Arc<Instrument> {
        &self.instrument
    }

    /// The exact state checker of [`Self::instrument`].
    pub fn checker(&self) -> &StateChecker {
        &self.checker
    }

    /// Increments with every accepted update (0 = as loaded from the file with no store).
    pub fn obstacles_version(&self) -> u64 {
        self.obstacles_version
    }

    /// [`etag_of`] the obstacle list.
    pub fn etag(&self) -> &str {
        &self.etag
    }

    /// The newest finished road map; `None` until the first build finished.
    pub fn map(&self) -> Option<&Arc<MapSnapshot>> {
        self.map.as_ref()
    }

    /// The current obstacle list, in order.
    pub fn obstacles(&self) -> &[BodyParams] {
        &self.instrument.params.obstacles
    }

    /// True when the map was built from exactly these obstacles.
    pub fn map_is_current(&self) -> bool {
        self.map
            .as_ref()
            .is_some_and(|m| m.obstacles_version == self.obstacles_version)
    }
}

/// Stable content hash of an obstacle list: the first 16 hex digits of the SHA-256 of its
/// compact JSON (serde field order; floats in shortest round-trip form). Stable across
/// restarts and builds; order matters.
pub fn etag_of(obstacles: &[BodyParams]) -> String {
    let json = serde_json::to_vec(obstacles).expect("obstacle params serialise");
    let digest = Sha256::digest(&json);
    digest[..8].iter().map(|b| format!("{b:02x}")).collect()
}

/// True when an allowed-contact side names a body (not a selector) that is absent.
fn names_missing_body(side: &str, names: &[&str]) -> bool {
    !side.starts_with('@') && !names.contains(&side)
}

/// The base instrument with `obstacles` instead of the file's. Allowed contacts that name an
/// obstacle which is not in the list are left out: they would suppress nothing, and keeping
/// them would make removing such an obstacle impossible. They apply again when an obstacle
/// of that name comes back.
pub(crate) fn build_instrument(
    base: &InstrumentParams,
    obstacles: Vec<BodyParams>,
) -> Result<Instrument, ModelError> {
    let mut p = base.clone();
    p.obstacles = obstacles;
    let names: Vec<&str> = p
        .bodies
        .iter()
        .chain(&p.obstacles)
        .map(|b| b.name.as_str())
        .collect();
    let kept: Vec<[String; 2]> = p
        .allowed_contacts
        .iter()
        .filter(|[a, b]| !names_missing_body(a, &names) && !names_missing_body(b, &names))
        .cloned()
        .collect();
    p.allowed_contacts = kept;
    Instrument::from_params(p)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::params::SphereParams;

    fn sphere(name: &str, x: f64) -> BodyParams {
        BodyParams {
            sphere: Some(SphereParams {
                center_m: [x, 0.0, 0.5],
                radius_m: 0.1,
            }),
            ..BodyParams::named(name)
        }
    }

    #[test]
    fn etag_is_stable_and_content_sensitive() {
        let a = vec![sphere("a", 1.0), sphere("b", 2.0)];
        assert_eq!(etag_of(&a), etag_of(&a.clone()));
        assert_eq!(etag_of(&a).len(), 16);
        assert_ne!(etag_of(&a), etag_of(&[sphere("a", 1.0), sphere("b", 2.1)]));
        assert_ne!(etag_of(&a), etag_of(&[sphere("b", 2.0), sphere("a", 1.0)]));
        // Fixed value: must never change between builds (it is persisted).
        assert_eq!(etag_of(&[]), "4f53cda18c2baa0c");
    }

    #[test]
    fn etag_survives_a_json_round_trip() {
        let a = vec![sphere("a", 0.1 + 0.2), sphere("b", -1.0 / 3.0)];
        let text = serde_json::to_string_pretty(&a).unwrap();
        let back: Vec<BodyParams> = serde_json::from_str(&text).unwrap();
        assert_eq!(etag_of(&a), etag_of(&back));
    }
}
