//! The ranges of obstacle and body geometry: every position and size a request, an
//! instrument file or the store can carry, in metres and degrees. Beyond them a number is
//! refused with its field named (gRPC OUT_OF_RANGE / INVALID_ARGUMENT, config file and key),
//! so no view, map or check ever meets 1e300 m.
//!
//! The floor: positions within ±[`FLOOR_HALF_M`] horizontally and [`HEIGHT_M`] vertically
//! (a neutron-scattering hall is a few tens of metres across; the margin leaves room for any
//! layout and none for a typo of six orders of magnitude). Sizes (box edges, heights, radii)
//! at most [`SIZE_M`] (the floor's width), paddings at most [`PADDING_M`], yaw within
//! ±[`YAW_DEG`].
//!
//! These functions are the one place shapes are checked; a new shape (a mesh) calls
//! [`position`] for each vertex.

use super::{FieldPath, ModelError};

/// Horizontal half-width of the floor, m: |x|, |y| of every position at most this.
pub const FLOOR_HALF_M: f64 = 100.0;
/// Vertical range of every position, m (below the floor for pits, above for cranes).
pub const HEIGHT_M: (f64, f64) = (-100.0, 100.0);
/// Largest size (box edge, cylinder height, radius), m.
pub const SIZE_M: f64 = 2.0 * FLOOR_HALF_M;
/// Largest safety padding, m.
pub const PADDING_M: f64 = 10.0;
/// Yaw of a box, degrees, inclusive.
pub const YAW_DEG: f64 = 360.0;

/// A position (m) on the floor; the error names `path`.
pub fn position(v: [f64; 3], path: FieldPath) -> Result<[f64; 3], ModelError> {
    let (z0, z1) = HEIGHT_M;
    let h = FLOOR_HALF_M;
    let ok = v.iter().all(|x| x.is_finite())
        && v[0].abs() <= h
        && v[1].abs() <= h
        && (z0..=z1).contains(&v[2]);
    if ok {
        Ok(v)
    } else {
        Err(ModelError::new(
            path,
            format!(
                "must be three finite numbers (m) on the floor: x and y within ±{h} m, z within [{z0}, {z1}] m; got {v:?}"
            ),
        ))
    }
}

/// A size (m) in (0, [`SIZE_M`]]; `what` says which ("radius (m)").
pub fn size(x: f64, path: FieldPath, what: &str) -> Result<f64, ModelError> {
    if x.is_finite() && x > 0.0 && x <= SIZE_M {
        Ok(x)
    } else {
        Err(ModelError::new(
            path,
            format!("{what} must be a finite number > 0 and at most {SIZE_M} m, got {x}"),
        ))
    }
}

/// Three box edges (m), each in (0, [`SIZE_M`]].
pub fn edges(v: [f64; 3], path: FieldPath) -> Result<[f64; 3], ModelError> {
    if v.iter().all(|x| x.is_finite() && *x > 0.0 && *x <= SIZE_M) {
        Ok(v)
    } else {
        Err(ModelError::new(
            path,
            format!("edges must be finite numbers > 0 and at most {SIZE_M} m, got {v:?}"),
        ))
    }
}

/// A padding (m) in [0, [`PADDING_M`]].
pub fn padding(x: f64, path: FieldPath) -> Result<f64, ModelError> {
    if x.is_finite() && (0.0..=PADDING_M).contains(&x) {
        Ok(x)
    } else {
        Err(ModelError::new(
            path,
            format!("must be a finite number within [0, {PADDING_M}] m, got {x}"),
        ))
    }
}

/// A yaw (degrees) within ±[`YAW_DEG`].
pub fn yaw(x: f64, path: FieldPath) -> Result<f64, ModelError> {
    if x.is_finite() && x.abs() <= YAW_DEG {
        Ok(x)
    } else {
        Err(ModelError::new(
            path,
            format!("must be a finite number within ±{YAW_DEG} degrees, got {x}"),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn positions_sizes_paddings_and_yaws_have_ranges() {
        let p = || FieldPath::from("obstacles[0].box.center_m");
        assert!(position([100.0, -100.0, 0.0], p()).is_ok());
        for bad in [
            [1e300, 0.0, 0.0],
            [1e6, 0.0, 0.0],
            [0.0, 100.5, 0.0],
            [0.0, 0.0, -101.0],
            [f64::NAN, 0.0, 0.0],
        ] {
            let e = position(bad, p()).unwrap_err();
            assert_eq!(e.path, p());
        }
        assert!(size(200.0, p(), "radius (m)").is_ok());
        for bad in [0.0, -1.0, 200.1, 1e6, f64::INFINITY] {
            assert!(size(bad, p(), "radius (m)").is_err(), "{bad}");
        }
        assert!(edges([0.1, 200.0, 3.0], p()).is_ok());
        assert!(edges([0.1, 1e6, 3.0], p()).is_err());
        assert!(padding(0.0, p()).is_ok() && padding(10.0, p()).is_ok());
        assert!(padding(10.5, p()).is_err() && padding(-0.1, p()).is_err());
        assert!(yaw(-360.0, p()).is_ok() && yaw(1e300, p()).is_err());
    }
}
