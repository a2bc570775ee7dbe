//! Time series of samples, as Parquet (one f64 column per quantity) or CSV.

use std::io::Write;
use std::path::Path;
use std::str::FromStr;

use landshark_dynamics::{Sample, SAMPLE_COLUMNS};

use crate::atomic::AtomicFile;
use crate::table::{read_table, ColumnKind, Field, TableWriter, Values};
use crate::StoreError;

/// Rows per Parquet row group.
const ROWS_PER_GROUP: usize = 16384;

/// Output file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    Parquet,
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

/// The fields of a trajectory table of the ideal models.
pub fn trajectory_fields() -> Vec<Field> {
    trajectory_fields_for(&SAMPLE_COLUMNS)
}

/// The fields of a trajectory table with the given columns (a model's
/// `ModelKind::columns`).
pub fn trajectory_fields_for(columns: &[&'static str]) -> Vec<Field> {
    columns
        .iter()
        .map(|&n| Field::new(n, ColumnKind::F64))
        .collect()
}

enum Sink {
    Parquet {
        writer: Box<TableWriter>,
        /// Row-major values, `width` to a row.
        buffer: Vec<f64>,
    },
    Csv {
        file: AtomicFile,
    },
}

/// Streams samples to a file that appears only when finished.
pub struct TrajectoryWriter {
    sink: Sink,
    rows: u64,
    /// Number of columns.
    width: usize,
}

impl TrajectoryWriter {
    /// Starts `path` with the ideal models' columns; `metadata` goes into
    /// the Parquet footer (CSV has none).
    pub fn create(
        path: &Path,
        format: Format,
        metadata: &[(String, String)],
        overwrite: bool,
    ) -> Result<Self, StoreError> {
        Self::create_with_columns(path, format, &SAMPLE_COLUMNS, metadata, overwrite)
    }

    /// Starts `path` with the given columns: the first `columns.len()`
    /// values of each [`Sample::row`].
    pub fn create_with_columns(
        path: &Path,
        format: Format,
        columns: &[&'static str],
        metadata: &[(String, String)],
        overwrite: bool,
    ) -> Result<Self, StoreError> {
        let width = columns.len();
        let sink = match format {
            Format::Parquet => Sink::Parquet {
                writer: Box::new(TableWriter::create(
                    path,
                    &trajectory_fields_for(columns),
                    metadata,
                    overwrite,
                )?),
                buffer: Vec::with_capacity(ROWS_PER_GROUP * width),
            },
            Format::Csv => {
                let mut file = AtomicFile::create(path, overwrite)?;
                let header = columns.join(",");
                writeln!(file.writer(), "{header}").map_err(|e| StoreError::io(path, e))?;
                Sink::Csv { file }
            }
        };
        Ok(Self {
            sink,
            rows: 0,
            width,
        })
    }

    pub fn push(&mut self, s: &Sample) -> Result<(), StoreError> {
        self.rows += 1;
        let width = self.width;
        // A row has exactly the writer's columns (missing values are NaN).
        let mut row = s.row();
        row.resize(width, f64::NAN);
        match &mut self.sink {
            Sink::Parquet { writer, buffer } => {
                buffer.extend_from_slice(&row);
                if buffer.len() == ROWS_PER_GROUP * width {
                    flush(writer, buffer, width)?;
                }
                Ok(())
            }
            Sink::Csv { file } => {
                let line = row
                    .iter()
                    .map(|v| format!("{v:?}"))
                    .collect::<Vec<_>>()
                    .join(",");
                let dest = file.dest().to_path_buf();
                writeln!(file.writer(), "{line}").map_err(|e| StoreError::io(&dest, e))
            }
        }
    }

    pub fn rows(&self) -> u64 {
        self.rows
    }

    pub fn finish(self) -> Result<(), StoreError> {
        match self.sink {
            Sink::Parquet {
                mut writer,
                mut buffer,
            } => {
                if !buffer.is_empty() || writer.rows() == 0 {
                    flush(&mut writer, &mut buffer, self.width)?;
                }
                (*writer).finish()
            }
            Sink::Csv { file } => file.commit(),
        }
    }
}

fn flush(writer: &mut TableWriter, buffer: &mut Vec<f64>, width: usize) -> Result<(), StoreError> {
    let columns: Vec<Values> = (0..width)
        .map(|j| Values::F64(buffer.iter().skip(j).step_by(width).copied().collect()))
        .collect();
    buffer.clear();
    writer.write(&columns)
}

/// Reads a trajectory written by [`TrajectoryWriter`] (Parquet).
pub fn read_trajectory(path: &Path) -> Result<Vec<Sample>, StoreError> {
    let t = read_table(path, &trajectory_fields())?;
    let cols: Vec<&[f64]> = SAMPLE_COLUMNS
        .iter()
        .map(|n| t.f64s(n).expect("checked by read_table"))
        .collect();
    Ok((0..t.rows())
        .map(|i| {
            let v = |j: usize| cols[j][i];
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
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(i: usize) -> Sample {
        Sample {
            t: i as f64 * 0.1,
            x: i as f64,
            rho: -(i as f64),
            joint: [1.0, 2.0],
            ..Default::default()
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
        assert_eq!(lines.next().unwrap(), SAMPLE_COLUMNS.join(","));
        assert!(lines
            .next()
            .unwrap()
            .starts_with("0.30000000000000004,3.0,"));
    }
}
