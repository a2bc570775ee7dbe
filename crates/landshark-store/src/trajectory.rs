//! Time series of samples, as Parquet (one f64 column per quantity) or CSV,
//! laid out by the one definition [`TRAJECTORY`].

use std::io::Write;
use std::path::Path;
use std::str::FromStr;

use landshark_dynamics::Sample;

use crate::atomic::AtomicFile;
use crate::schema::{ColumnDef, Extract, TableDef};
use crate::table::{read_table, Field, TableWriter};
use crate::StoreError;

/// Rows per Parquet row group.
const ROWS_PER_GROUP: usize = 16384;

/// Output file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Apache Parquet, with the spec and column descriptions in the footer.
    Parquet,
    /// Comma-separated values with a header line.
    Csv,
}

impl FromStr for Format {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "parquet" => Ok(Format::Parquet),
            "csv" => Ok(Format::Csv),
            other => Err(format!("unknown format \"{other}\"; use parquet or csv")),
        }
    }
}

const fn col(
    name: &'static str,
    unit: &'static str,
    description: &'static str,
    value: fn(&Sample) -> f64,
) -> ColumnDef<Sample> {
    ColumnDef {
        name,
        unit,
        description,
        value: Extract::F64(value),
    }
}

/// The columns of a trajectory table: the pose, joint and body-velocity
/// columns and the torque, energy and joint-position columns are the same
/// in every table; rho, rho_dot and the multipliers (whose meaning depends
/// on the model) and the model's own extra columns are given.
macro_rules! trajectory_columns {
    ($rho:expr, $rho_dot:expr, $multiplier1:expr, $multiplier2:expr $(, $extra:expr)* $(,)?) => {
        &[
            col("t", "s", "time", |s| s.t),
            col("x", "m", "x of the centre of mass", |s| s.x),
            col("y", "m", "y of the centre of mass", |s| s.y),
            col(
                "theta",
                "rad",
                "heading of the bisector of the links (`(alpha + beta) / 2`)",
                |s| s.theta,
            ),
            col(
                "phi",
                "rad",
                "joint angle: half the angle between the links, prescribed by the gait",
                |s| s.phi,
            ),
            col("phi_dot", "rad/s", "joint rate `d phi / dt`", |s| s.phi_dot),
            col(
                "xi_x",
                "m/s",
                "body velocity along the bisector (eq. 17: the centre-of-mass velocity turned by `-theta`)",
                |s| s.xi[0],
            ),
            col(
                "xi_y",
                "m/s",
                "body velocity across the bisector (eq. 17)",
                |s| s.xi[1],
            ),
            col("xi_theta", "rad/s", "turning rate `d theta / dt`", |s| {
                s.xi[2]
            }),
            $rho,
            $rho_dot,
            $multiplier1,
            $multiplier2,
            col(
                "tau",
                "N m",
                "joint torque that makes the joint follow the gait (eq. 14); with the reduced model, the torque the full model needs for the same motion",
                |s| s.tau,
            ),
            col("kinetic_energy", "J", "kinetic energy (eq. 8)", |s| {
                s.kinetic_energy
            }),
            col(
                "joint_x",
                "m",
                "x of the revolute joint (the paper's linkage point)",
                |s| s.joint[0],
            ),
            col("joint_y", "m", "y of the revolute joint", |s| s.joint[1]),
            $($extra,)*
        ]
    };
}

/// The output of `landshark simulate` and `landshark stop` (Parquet or CSV):
/// every column, its unit and meaning, and how it is read off a [`Sample`].
pub const TRAJECTORY: TableDef<Sample> = TableDef {
    file: "simulate output (Parquet or CSV)",
    row: "output instant: every `output_dt` seconds from 0, and a last row at `t_end`",
    notes: "All columns are float64 and never null. `(x, y)` is the centre of mass of the two \
links; `alpha = theta - phi` and `beta = theta + phi` are the headings of link 1 and link 2. \
The CSV file has the same columns in the same order, with a header line and no metadata; the \
Parquet footer holds the spec (`landshark.spec`) and this description (`landshark.description`).",
    columns: trajectory_columns!(
        col(
            "rho",
            "kg m/s",
            "scaled nonholonomic momentum (eqs. 19-22); with the full model computed from its state",
            |s| s.rho,
        ),
        col(
            "rho_dot",
            "kg m/s^2",
            "`d rho / dt`: with the full model measured from its accelerations, with the reduced model eq. 24",
            |s| s.rho_dot,
        ),
        col(
            "multiplier1",
            "N",
            "Lagrange multiplier of the no-sideslip constraint of wheel pair 1 (the lateral wheel force, eq. 13 sign convention); with the reduced model, the multiplier the full model needs to follow the same motion",
            |s| s.multipliers[0],
        ),
        col(
            "multiplier2",
            "N",
            "Lagrange multiplier of the no-sideslip constraint of wheel pair 2 (as multiplier1)",
            |s| s.multipliers[1],
        ),
    ),
};

/// The output of `simulate` and `stop` with a `[slip]` table: the columns of
/// [`TRAJECTORY`] (with the slip meaning of the multipliers and of rho),
/// then the slip model's own.
pub const SLIP_TRAJECTORY: TableDef<Sample> = TableDef {
    file: "simulate output with wheel skid (Parquet or CSV)",
    row: "output instant: every `output_dt` seconds from 0, and a last row at `t_end`",
    notes: "All columns are float64. The slip models replace the two no-sideslip constraints by a force law at each wheel pair (docs/derivation.md, \"Wheel skid\"); `u_i`, `w_i` are the rolling and lateral speeds of wheel pair i.",
    columns: trajectory_columns!(
        col(
            "rho",
            "kg m/s",
            "scaled nonholonomic momentum (eqs. 19-22) computed from the state with its ideal definition: the momentum along the direction the ideal constraints leave free; under slip it no longer fixes the velocity, and rho = 0 is not rest",
            |s| s.rho,
        ),
        col(
            "rho_dot",
            "kg m/s^2",
            "`d rho / dt` measured from the slip model's accelerations",
            |s| s.rho_dot,
        ),
        col(
            "multiplier1",
            "N",
            "wheel pair 1: with the linear skid law its multiplier delta / a (the force on the robot is -multiplier1 along the axle normal rotated by delta, eqs. 26-29), with linear-directional delta sign(u) / a; with the Pacejka law minus its lateral tyre force",
            |s| s.multipliers[0],
        ),
        col(
            "multiplier2",
            "N",
            "wheel pair 2 (as multiplier1)",
            |s| s.multipliers[1],
        ),
        col(
            "delta",
            "rad",
            "wheel pair 1 (link 1): linear laws, the skid angle (principal value, jumps by pi where the wheel reverses); Pacejka, the slip angle atan(w / sqrt(u^2 + v_eps^2))",
            |s| s.slip.map_or(f64::NAN, |x| x.angle[0]),
        ),
        col("gamma", "rad", "wheel pair 2 (link 2): as delta", |s| {
            s.slip.map_or(f64::NAN, |x| x.angle[1])
        }),
        col(
            "slip_speed1",
            "m/s",
            "lateral speed of wheel pair 1 along its axle",
            |s| s.slip.map_or(f64::NAN, |x| x.slip_speed[0]),
        ),
        col(
            "slip_speed2",
            "m/s",
            "lateral speed of wheel pair 2 along its axle",
            |s| s.slip.map_or(f64::NAN, |x| x.slip_speed[1]),
        ),
        col(
            "dissipated_energy",
            "J",
            "energy dissipated by the wheels since t = 0 (integrated power -sum F_i . v_i); zero up to rounding for the workless linear laws",
            |s| s.slip.map_or(f64::NAN, |x| x.dissipated_energy),
        ),
        col(
            "joint_work",
            "J",
            "work done by the joint since t = 0, int tau phi_dot dt (integrated); kinetic_energy - kinetic_energy(0) = joint_work - dissipated_energy",
            |s| s.slip.map_or(f64::NAN, |x| x.joint_work),
        ),
    ),
};

/// The table of a model's output.
pub fn trajectory_for(model: &landshark_dynamics::ModelKind) -> &'static TableDef<Sample> {
    match model.slip() {
        Some(_) => &SLIP_TRAJECTORY,
        None => &TRAJECTORY,
    }
}
/// The fields of a trajectory table.
pub fn trajectory_fields() -> Vec<Field> {
    TRAJECTORY.fields()
}

/// One sample's values, in the order of [`TRAJECTORY`].
pub fn trajectory_row(s: &Sample) -> Vec<f64> {
    table_row(&TRAJECTORY, s)
}

/// One sample's values, in the order of `def`.
pub fn table_row(def: &TableDef<Sample>, s: &Sample) -> Vec<f64> {
    def.columns
        .iter()
        .map(|c| match c.value {
            Extract::F64(f) => f(s),
            // Every trajectory column is defined by `col`, as F64.
            _ => f64::NAN,
        })
        .collect()
}

enum Sink {
    Parquet {
        writer: Box<TableWriter>,
        buffer: Vec<Sample>,
    },
    Csv {
        file: AtomicFile,
    },
}

/// Streams samples to a file that appears only when finished.
pub struct TrajectoryWriter {
    sink: Sink,
    rows: u64,
    def: &'static TableDef<Sample>,
}

impl TrajectoryWriter {
    /// Starts `path` with the ideal models' table; `metadata` goes into the
    /// Parquet footer (CSV has none).
    pub fn create(
        path: &Path,
        format: Format,
        metadata: &[(String, String)],
        overwrite: bool,
    ) -> Result<Self, StoreError> {
        Self::create_for(&TRAJECTORY, path, format, metadata, overwrite)
    }

    /// Starts `path` with the table `def` (see [`trajectory_for`]).
    pub fn create_for(
        def: &'static TableDef<Sample>,
        path: &Path,
        format: Format,
        metadata: &[(String, String)],
        overwrite: bool,
    ) -> Result<Self, StoreError> {
        let sink = match format {
            Format::Parquet => Sink::Parquet {
                writer: Box::new(TableWriter::create(
                    path,
                    &def.fields(),
                    &with_description(def, metadata),
                    overwrite,
                )?),
                buffer: Vec::with_capacity(ROWS_PER_GROUP),
            },
            Format::Csv => {
                let mut file = AtomicFile::create(path, overwrite)?;
                let header = def.names().join(",");
                writeln!(file.writer()?, "{header}").map_err(|e| StoreError::write(path, e))?;
                Sink::Csv { file }
            }
        };
        Ok(Self { sink, rows: 0, def })
    }

    /// Appends one sample.
    pub fn push(&mut self, s: &Sample) -> Result<(), StoreError> {
        self.rows += 1;
        match &mut self.sink {
            Sink::Parquet { writer, buffer } => {
                buffer.push(*s);
                if buffer.len() == ROWS_PER_GROUP {
                    flush(self.def, writer, buffer)?;
                }
                Ok(())
            }
            Sink::Csv { file } => {
                let line = table_row(self.def, s)
                    .iter()
                    .map(|v| format!("{v:?}"))
                    .collect::<Vec<_>>()
                    .join(",");
                let dest = file.dest().to_path_buf();
                writeln!(file.writer()?, "{line}").map_err(|e| StoreError::write(&dest, e))
            }
        }
    }

    /// Samples pushed so far.
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// Writes the rest and moves the file into place.
    pub fn finish(self) -> Result<(), StoreError> {
        match self.sink {
            Sink::Parquet {
                mut writer,
                mut buffer,
            } => {
                if !buffer.is_empty() || writer.rows() == 0 {
                    flush(self.def, &mut writer, &mut buffer)?;
                }
                (*writer).finish()?;
            }
            Sink::Csv { file } => {
                file.commit()?;
            }
        }
        Ok(())
    }
}

/// `metadata` with the table's description appended (unless given).
fn with_description(
    def: &TableDef<Sample>,
    metadata: &[(String, String)],
) -> Vec<(String, String)> {
    let mut md = metadata.to_vec();
    if !md.iter().any(|(k, _)| k == "landshark.description") {
        md.push(("landshark.description".into(), def.footer_description()));
    }
    md
}

fn flush(
    def: &TableDef<Sample>,
    writer: &mut TableWriter,
    buffer: &mut Vec<Sample>,
) -> Result<(), StoreError> {
    let columns = def.columns(buffer);
    buffer.clear();
    writer.write(columns)
}

/// Reads a trajectory written by [`TrajectoryWriter`] (Parquet).
pub fn read_trajectory(path: &Path) -> Result<Vec<Sample>, StoreError> {
    let t = read_table(path, &trajectory_fields())?;
    let col = |name: &str| -> Result<&[f64], StoreError> {
        t.f64s(name).ok_or_else(|| {
            StoreError::schema(path, format!("column `{name}` is missing or not float64"))
        })
    };
    let [t_, x, y, theta, phi, phi_dot, xi_x, xi_y, xi_theta, rho, rho_dot, m1, m2, tau, ke, jx, jy] =
        [
            "t",
            "x",
            "y",
            "theta",
            "phi",
            "phi_dot",
            "xi_x",
            "xi_y",
            "xi_theta",
            "rho",
            "rho_dot",
            "multiplier1",
            "multiplier2",
            "tau",
            "kinetic_energy",
            "joint_x",
            "joint_y",
        ]
        .map(col);
    let (t_, x, y, theta, phi, phi_dot) = (t_?, x?, y?, theta?, phi?, phi_dot?);
    let (xi_x, xi_y, xi_theta, rho, rho_dot) = (xi_x?, xi_y?, xi_theta?, rho?, rho_dot?);
    let (m1, m2, tau, ke, jx, jy) = (m1?, m2?, tau?, ke?, jx?, jy?);
    Ok((0..t.rows())
        .map(|i| Sample {
            t: t_[i],
            x: x[i],
            y: y[i],
            theta: theta[i],
            phi: phi[i],
            phi_dot: phi_dot[i],
            xi: [xi_x[i], xi_y[i], xi_theta[i]],
            rho: rho[i],
            rho_dot: rho_dot[i],
            multipliers: [m1[i], m2[i]],
            tau: tau[i],
            kinetic_energy: ke[i],
            joint: [jx[i], jy[i]],
            slip: None,
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sample whose every field differs from every other, so that a
    /// column written or read under another column's name shows.
    fn sample(i: usize) -> Sample {
        let v = |k: usize| (i * 17 + k) as f64 + 0.5;
        Sample {
            t: v(0),
            x: v(1),
            y: v(2),
            theta: v(3),
            phi: v(4),
            phi_dot: v(5),
            xi: [v(6), v(7), v(8)],
            rho: v(9),
            rho_dot: v(10),
            multipliers: [v(11), v(12)],
            tau: v(13),
            kinetic_energy: v(14),
            joint: [v(15), v(16)],
            slip: None,
        }
    }

    #[test]
    fn parquet_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.parquet");
        let mut w = TrajectoryWriter::create(&p, Format::Parquet, &[], false).unwrap();
        for i in 0..40000 {
            w.push(&sample(i)).unwrap();
        }
        w.finish().unwrap();
        let back = read_trajectory(&p).unwrap();
        assert_eq!(back.len(), 40000);
        assert_eq!(back[39999], sample(39999));
    }

    #[test]
    fn csv_has_header_and_rows() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.csv");
        let mut w = TrajectoryWriter::create(&p, Format::Csv, &[], false).unwrap();
        w.push(&sample(3)).unwrap();
        w.finish().unwrap();
        let text = std::fs::read_to_string(p).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next().unwrap(), TRAJECTORY.names().join(","));
        assert!(lines.next().unwrap().starts_with("51.5,52.5,53.5,"));
    }
}
