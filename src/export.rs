//! Waypoints as commands for instrument control software: NICOS, NOMAD, SICS, or CSV.
//! Angles are motor degrees; only axes that change between waypoints are written.

use crate::model::{Axis, Instrument, Pose};

/// Target format of an export.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum ExportFormat {
    /// `maw(mtt, 60.0, stt, -60.0)` with the instrument's motor names.
    Nicos,
    /// `dr a4 -60.0 a2 60.0` (NOMAD and SICS address axes as a1..a6).
    Nomad,
    /// `drive a4 -60.0 a2 60.0`.
    Sics,
    /// `a1,a2,a3,a4,a5,a6` header and one row per waypoint.
    Csv,
}

impl std::str::FromStr for ExportFormat {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "nicos" => Ok(ExportFormat::Nicos),
            "nomad" => Ok(ExportFormat::Nomad),
            "sics" => Ok(ExportFormat::Sics),
            "csv" => Ok(ExportFormat::Csv),
            other => Err(format!(
                "unknown export format '{other}' (nicos, nomad, sics, csv)"
            )),
        }
    }
}

/// Scattering axes first (a4, a2, a6), then the crystal axes: the order NOMAD/SICS users write.
const ORDER: [Axis; 6] = [Axis::A4, Axis::A2, Axis::A6, Axis::A3, Axis::A1, Axis::A5];

/// Changes from `prev` to `next` (|Δ| > 1e-6°) in export order.
fn changes(prev: Option<&Pose>, next: &Pose) -> Vec<(Axis, f64)> {
    ORDER
        .iter()
        .filter(|a| prev.is_none_or(|p| (p.get(**a) - next.get(**a)).abs() > 1e-6))
        .map(|a| (*a, next.get(*a)))
        .collect()
}

/// The waypoints (the first is the start pose: it is not driven to) as one script.
pub fn export(inst: &Instrument, waypoints: &[Pose], format: ExportFormat) -> String {
    let mut out = String::new();
    if format == ExportFormat::Csv {
        out.push_str("a1,a2,a3,a4,a5,a6\n");
        for w in waypoints {
            let row: Vec<String> = Axis::ALL
                .iter()
                .map(|a| format!("{:.6}", w.get(*a)))
                .collect();
            out.push_str(&row.join(","));
            out.push('\n');
        }
        return out;
    }
    for pair in waypoints.windows(2) {
        let moves = changes(Some(&pair[0]), &pair[1]);
        if moves.is_empty() {
            continue;
        }
        let line = match format {
            ExportFormat::Nicos => {
                let args: Vec<String> = moves
                    .iter()
                    .map(|(a, v)| format!("{}, {:.4}", inst.axis(*a).motor, v))
                    .collect();
                format!("maw({})", args.join(", "))
            }
            ExportFormat::Nomad | ExportFormat::Sics => {
                let verb = if format == ExportFormat::Nomad {
                    "dr"
                } else {
                    "drive"
                };
                let args: Vec<String> = moves.iter().map(|(a, v)| format!("{a} {v:.4}")).collect();
                format!("{verb} {}", args.join(" "))
            }
            ExportFormat::Csv => unreachable!("handled above"),
        };
        out.push_str(&line);
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nicos_nomad_sics_and_csv() {
        let inst = crate::instrument_file::load_instrument(None).unwrap();
        let a = inst.current;
        let b = a
            .with(Axis::A4, -60.0)
            .with(Axis::A2, 60.0)
            .with(Axis::A1, 30.0);
        let c = b.with(Axis::A4, -50.0);
        let w = [a, b, c];
        assert_eq!(
            export(&inst, &w, ExportFormat::Nicos),
            "maw(stt, -60.0000, mtt, 60.0000, mth, 30.0000)\nmaw(stt, -50.0000)\n"
        );
        assert_eq!(
            export(&inst, &w, ExportFormat::Nomad),
            "dr a4 -60.0000 a2 60.0000 a1 30.0000\ndr a4 -50.0000\n"
        );
        assert!(export(&inst, &w, ExportFormat::Sics).starts_with("drive a4 -60.0000 a2 60.0000"));
        let csv = export(&inst, &w, ExportFormat::Csv);
        assert_eq!(csv.lines().count(), 4);
        assert!(csv
            .lines()
            .nth(2)
            .unwrap()
            .starts_with("30.000000,60.000000,45.000000,-60.000000"));
        assert!("NICOS".parse::<ExportFormat>().is_ok());
        assert!("tango".parse::<ExportFormat>().is_err());
    }
}
