//! # landshark-store
//!
//! Where landshark's results go on disk:
//!
//! * [`atomic`]: every file is written to a temporary name beside its
//!   destination and renamed into place when complete (then the directory
//!   is synced), so an interrupted run never leaves a half-written result;
//!   temporaries of dead runs are recognised and removed;
//! * [`manifest`]: SHA-256 digests of finished files (`sha256sum` format),
//!   the completion marker against which every later read is verified;
//! * [`lock`]: advisory locks that keep two runs out of one directory;
//! * [`table`]: typed columnar tables to and from Parquet, one row group per
//!   write, with key-value metadata in the footer (nothing time-dependent,
//!   so the same input gives the same bytes);
//! * [`schema`]: one definition per table (name, type, unit, meaning and
//!   value of every column), from which the fields, the row groups, the
//!   footer description and docs/SCHEMA.md are generated;
//! * [`trajectory`]: time series of [`landshark_dynamics::Sample`]s as
//!   Parquet or CSV.

pub mod atomic;
mod error;
pub mod lock;
pub mod manifest;
pub mod schema;
pub mod table;
pub mod trajectory;

pub use atomic::{AtomicFile, DigestKind, Durability};
pub use error::StoreError;
pub use schema::{ColumnDef, Extract, TableDef};
pub use table::{
    column_names, concat, concat_regrouped, for_each_row_group, read_footer, read_metadata,
    read_table, Column, ColumnKind, Field, Table, TableWriter, Values, Written,
};
pub use trajectory::{read_trajectory, Format, TrajectoryWriter};
