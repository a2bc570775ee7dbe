//! Typed columnar tables and their Parquet form.
//!
//! A [`TableWriter`] writes one row group per [`TableWriter::write`], so the
//! layout of a file depends only on how the caller groups rows, never on
//! timing or thread count. Footer key-value metadata is set once, at
//! creation.
//!
//! Scratch tables ([`TableWriter::create_scratch`]), which only landshark
//! reads back (a sweep's chunks, decoded once into the results), are Arrow
//! IPC files instead: the same columns and metadata, one record batch per
//! row group, and no encoding, which for Parquet's dictionaries, statistics
//! and compression was most of the cost of saving a chunk. Every reader
//! here takes either format (told apart by their magic bytes).

use std::collections::BTreeMap;
use std::fs::File;
use std::path::Path;
use std::sync::Arc;

use arrow_array::{
    Array, ArrayRef, BooleanArray, Float64Array, Int64Array, RecordBatch, StringArray,
};
use arrow_schema::{DataType, Field as ArrowField, Schema, SchemaRef};
use parquet::arrow::arrow_reader::{
    ArrowReaderMetadata, ArrowReaderOptions, ParquetRecordBatchReaderBuilder,
};
use parquet::arrow::arrow_writer::{
    compute_leaves, ArrowColumnChunk, ArrowColumnWriter, ArrowRowGroupWriterFactory,
};
use parquet::arrow::{ArrowWriter, ProjectionMask};
use parquet::basic::{Compression, Encoding};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use parquet::file::writer::SerializedFileWriter;
use rayon::prelude::*;

use arrow_ipc::reader::FileReader;
use arrow_ipc::writer::FileWriter;

use crate::atomic::{AtomicFile, AtomicWriter, DigestKind, Durability};
use crate::StoreError;

/// Logical type of a column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColumnKind {
    /// `f64`, never null.
    F64,
    /// `f64` that may be null (written as a nullable column).
    OptF64,
    /// `i64`, never null.
    I64,
    /// `i64` that may be null.
    OptI64,
    /// UTF-8 text.
    Str,
    /// A boolean.
    Bool,
}

/// A column's name and type, and (for the Arrow schema's field metadata)
/// its unit and meaning.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Field {
    /// Column name.
    pub name: &'static str,
    /// Storage type.
    pub kind: ColumnKind,
    /// Physical unit; empty when dimensionless or unknown.
    pub unit: &'static str,
    /// What the column means; empty when not given.
    pub description: &'static str,
}

impl Field {
    /// A field without unit or description (enough to read a column).
    pub const fn new(name: &'static str, kind: ColumnKind) -> Self {
        Self::described(name, kind, "", "")
    }

    /// A field with its unit and meaning, written into the Arrow schema as
    /// the field metadata keys `unit` and `description`.
    pub const fn described(
        name: &'static str,
        kind: ColumnKind,
        unit: &'static str,
        description: &'static str,
    ) -> Self {
        Self {
            name,
            kind,
            unit,
            description,
        }
    }
}

/// The values of one column.
#[derive(Debug, Clone, PartialEq)]
pub enum Values {
    /// Numbers.
    F64(Vec<f64>),
    /// Numbers or nulls.
    OptF64(Vec<Option<f64>>),
    /// Integers.
    I64(Vec<i64>),
    /// Integers or nulls.
    OptI64(Vec<Option<i64>>),
    /// Text.
    Str(Vec<String>),
    /// Booleans.
    Bool(Vec<bool>),
}

impl Values {
    /// Number of values.
    pub fn len(&self) -> usize {
        match self {
            Values::F64(v) => v.len(),
            Values::OptF64(v) => v.len(),
            Values::I64(v) => v.len(),
            Values::OptI64(v) => v.len(),
            Values::Str(v) => v.len(),
            Values::Bool(v) => v.len(),
        }
    }

    /// True when there are no values.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn kind(&self) -> ColumnKind {
        match self {
            Values::F64(_) => ColumnKind::F64,
            Values::OptF64(_) => ColumnKind::OptF64,
            Values::I64(_) => ColumnKind::I64,
            Values::OptI64(_) => ColumnKind::OptI64,
            Values::Str(_) => ColumnKind::Str,
            Values::Bool(_) => ColumnKind::Bool,
        }
    }

    /// The Arrow array of these values; numbers without nulls keep their
    /// buffer (no copy).
    pub(crate) fn into_array(self) -> ArrayRef {
        match self {
            Values::F64(v) => Arc::new(Float64Array::from(v)),
            Values::OptF64(v) => Arc::new(Float64Array::from(v)),
            Values::I64(v) => Arc::new(Int64Array::from(v)),
            Values::OptI64(v) => Arc::new(Int64Array::from(v)),
            Values::Str(v) => Arc::new(StringArray::from_iter_values(v.iter())),
            Values::Bool(v) => Arc::new(BooleanArray::from(v)),
        }
    }

    fn append_array(&mut self, a: &dyn Array) -> Option<()> {
        match self {
            Values::F64(v) => {
                let a = a.as_any().downcast_ref::<Float64Array>()?;
                v.extend(a.values().iter().copied());
            }
            Values::OptF64(v) => {
                let a = a.as_any().downcast_ref::<Float64Array>()?;
                v.extend(a.iter());
            }
            Values::I64(v) => {
                let a = a.as_any().downcast_ref::<Int64Array>()?;
                v.extend(a.values().iter().copied());
            }
            Values::OptI64(v) => {
                let a = a.as_any().downcast_ref::<Int64Array>()?;
                v.extend(a.iter());
            }
            Values::Str(v) => {
                let a = a.as_any().downcast_ref::<StringArray>()?;
                v.extend(a.iter().map(|s| s.unwrap_or_default().to_string()));
            }
            Values::Bool(v) => {
                let a = a.as_any().downcast_ref::<BooleanArray>()?;
                v.extend(a.iter().map(|b| b.unwrap_or(false)));
            }
        }
        Some(())
    }

    fn extend(&mut self, other: Values) {
        match (self, other) {
            (Values::F64(a), Values::F64(b)) => a.extend(b),
            (Values::OptF64(a), Values::OptF64(b)) => a.extend(b),
            (Values::I64(a), Values::I64(b)) => a.extend(b),
            (Values::OptI64(a), Values::OptI64(b)) => a.extend(b),
            (Values::Str(a), Values::Str(b)) => a.extend(b),
            (Values::Bool(a), Values::Bool(b)) => a.extend(b),
            _ => unreachable!("columns of one table have one type"),
        }
    }

    fn empty(kind: ColumnKind) -> Self {
        match kind {
            ColumnKind::F64 => Values::F64(Vec::new()),
            ColumnKind::OptF64 => Values::OptF64(Vec::new()),
            ColumnKind::I64 => Values::I64(Vec::new()),
            ColumnKind::OptI64 => Values::OptI64(Vec::new()),
            ColumnKind::Str => Values::Str(Vec::new()),
            ColumnKind::Bool => Values::Bool(Vec::new()),
        }
    }
}

fn data_type(kind: ColumnKind) -> (DataType, bool) {
    match kind {
        ColumnKind::F64 => (DataType::Float64, false),
        ColumnKind::OptF64 => (DataType::Float64, true),
        ColumnKind::I64 => (DataType::Int64, false),
        ColumnKind::OptI64 => (DataType::Int64, true),
        ColumnKind::Str => (DataType::Utf8, false),
        ColumnKind::Bool => (DataType::Boolean, false),
    }
}

fn schema(fields: &[Field]) -> SchemaRef {
    Arc::new(Schema::new(
        fields
            .iter()
            .map(|f| {
                let (dt, nullable) = data_type(f.kind);
                let metadata: BTreeMap<String, String> =
                    [("unit", f.unit), ("description", f.description)]
                        .into_iter()
                        .filter(|(_, v)| !v.is_empty())
                        .map(|(k, v)| (k.to_string(), v.to_string()))
                        .collect();
                ArrowField::new(f.name, dt, nullable).with_metadata(metadata)
            })
            .collect::<Vec<_>>(),
    ))
}

/// `schema` with the footer keys as its own metadata, the schema a Parquet
/// file embeds: pyarrow (and pandas through it) show a table's metadata
/// from there, and keep it when they write the table again; the Parquet
/// key-value metadata alone is seen only by readers of the raw footer.
fn with_metadata(schema: &SchemaRef, metadata: &[(String, String)]) -> SchemaRef {
    Arc::new(
        Schema::clone(schema).with_metadata(
            metadata
                .iter()
                .map(|(k, v)| (k.clone(), v.clone()))
                .collect::<std::collections::HashMap<_, _>>(),
        ),
    )
}

/// One column of a table read back.
#[derive(Debug, Clone, PartialEq)]
pub struct Column {
    /// Column name.
    pub name: String,
    /// Its values.
    pub values: Values,
}

/// A whole table read back from Parquet.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// The footer's key-value metadata.
    pub metadata: BTreeMap<String, String>,
    /// The columns read, in the order asked for.
    pub columns: Vec<Column>,
    /// Number of row groups read.
    pub row_groups: usize,
}

impl Table {
    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.columns.first().map_or(0, |c| c.values.len())
    }

    /// The column called `name`.
    pub fn column(&self, name: &str) -> Option<&Values> {
        self.columns
            .iter()
            .find(|c| c.name == name)
            .map(|c| &c.values)
    }

    /// The column called `name` if it holds non-null numbers.
    pub fn f64s(&self, name: &str) -> Option<&[f64]> {
        match self.column(name)? {
            Values::F64(v) => Some(v),
            _ => None,
        }
    }

    /// The column called `name` if it holds text.
    pub fn strs(&self, name: &str) -> Option<&[String]> {
        match self.column(name)? {
            Values::Str(v) => Some(v),
            _ => None,
        }
    }
}

/// Writes a table to Parquet, atomically.
pub struct TableWriter {
    fields: Vec<Field>,
    schema: SchemaRef,
    writer: Sink,
    file: AtomicFile,
    rows: usize,
}

/// The encoder behind a [`TableWriter`].
enum Sink {
    Parquet(ParquetSink),
    /// A scratch table; its metadata goes into the footer at the end,
    /// with the row count.
    Ipc(FileWriter<AtomicWriter>, Vec<(String, String)>),
}

/// The properties of every Parquet file landshark writes.
fn writer_properties(fields: &[Field], metadata: &[(String, String)]) -> WriterProperties {
    let kv = metadata
        .iter()
        .map(|(k, v)| KeyValue::new(k.clone(), v.clone()))
        .collect();
    // Column-chunk statistics only (no page index): readers still prune
    // row groups, and the writer keeps less per row group in memory
    // until the footer is written, which matters for sweeps of many chunks.
    let mut props = WriterProperties::builder()
        .set_compression(Compression::SNAPPY)
        .set_statistics_enabled(parquet::file::properties::EnabledStatistics::Chunk)
        .set_key_value_metadata(Some(kv))
        .set_max_row_group_row_count(None);
    // No dictionary for floats: measured values rarely repeat, so the
    // writer hashed every one only to fall back to plain pages. Without
    // it fig2's final assembly took 0.24 s instead of 0.33 s and its
    // cells.parquet is 12.6 MB instead of 14.5 (docs/BENCHMARKS.md).
    // Integers are numbers of cells and points (runs of consecutive
    // values), counts and signs (a few values): delta-packed, not hashed
    // into a dictionary. fig2's `cell` column went from 192 KB to 103
    // bytes, `cells.parquet` from 12.6 MB to 11.6 (eleventh pass).
    for f in fields {
        match f.kind {
            ColumnKind::F64 | ColumnKind::OptF64 => {
                props = props.set_column_dictionary_enabled(f.name.into(), false);
            }
            ColumnKind::I64 | ColumnKind::OptI64 => {
                props = props
                    .set_column_dictionary_enabled(f.name.into(), false)
                    .set_column_encoding(f.name.into(), Encoding::DELTA_BINARY_PACKED);
            }
            ColumnKind::Str | ColumnKind::Bool => {}
        }
    }
    props.build()
}

/// What `ArrowWriter` does, with the columns of each batch encoded on
/// rayon's pool: each column has its own encoder, fed the same leaves in
/// the same order, so the file is the same bytes, and the final assembly
/// of a sweep (which has the pool to itself) encodes on every core.
struct ParquetSink {
    file: SerializedFileWriter<AtomicWriter>,
    factory: ArrowRowGroupWriterFactory,
    /// The encoders of the row group being written, one per column.
    columns: Option<Vec<ArrowColumnWriter>>,
}

impl ParquetSink {
    fn new(writer: ArrowWriter<AtomicWriter>) -> parquet::errors::Result<Self> {
        let (file, factory) = writer.into_serialized_writer()?;
        Ok(Self {
            file,
            factory,
            columns: None,
        })
    }

    fn write(&mut self, schema: &Schema, batch: &RecordBatch) -> parquet::errors::Result<()> {
        // ArrowWriter skips empty batches, even before a row group begins.
        if batch.num_rows() == 0 {
            return Ok(());
        }
        let columns = match &mut self.columns {
            Some(c) => c,
            none => none.insert(
                self.factory
                    .create_column_writers(self.file.flushed_row_groups().len())?,
            ),
        };
        let mut leaves = Vec::with_capacity(columns.len());
        for (field, array) in schema.fields().iter().zip(batch.columns()) {
            leaves.extend(compute_leaves(field, array)?);
        }
        if leaves.len() != columns.len() {
            return Err(parquet::errors::ParquetError::General(format!(
                "{} leaf columns for {} encoders",
                leaves.len(),
                columns.len()
            )));
        }
        columns
            .par_iter_mut()
            .zip(leaves.par_iter())
            .try_for_each(|(w, leaf)| w.write(leaf))
    }

    fn end_row_group(&mut self) -> parquet::errors::Result<()> {
        let Some(columns) = self.columns.take() else {
            return Ok(());
        };
        let chunks: Vec<ArrowColumnChunk> = columns
            .into_par_iter()
            .map(ArrowColumnWriter::close)
            .collect::<parquet::errors::Result<_>>()?;
        let mut row_group = self.file.next_row_group()?;
        for chunk in chunks {
            chunk.append_to_row_group(&mut row_group)?;
        }
        row_group.close()?;
        Ok(())
    }

    fn into_inner(mut self) -> parquet::errors::Result<AtomicWriter> {
        self.end_row_group()?;
        self.file.into_inner()
    }
}

/// Footer key of a scratch table: its row count, which an Arrow IPC
/// footer does not hold (read back by [`read_footer`], never shown).
const ROWS_KEY: &str = "landshark.store.rows";

/// The first bytes of an Arrow IPC file.
const IPC_MAGIC: &[u8; 6] = b"ARROW1";

impl TableWriter {
    /// Starts `path` with the given columns and footer metadata.
    pub fn create(
        path: &Path,
        fields: &[Field],
        metadata: &[(String, String)],
        overwrite: bool,
    ) -> Result<Self, StoreError> {
        Self::start(
            path,
            fields,
            overwrite,
            DigestKind::Sha256,
            |file, schema| {
                let props = writer_properties(fields, metadata);
                let writer =
                    ArrowWriter::try_new(file, with_metadata(schema, metadata), Some(props))
                        .and_then(ParquetSink::new)
                        .map_err(|e| StoreError::write(path, e))?;
                Ok(Sink::Parquet(writer))
            },
        )
    }

    /// Starts a scratch table at `path`: an Arrow IPC file with the same
    /// columns, metadata and row groups as [`TableWriter::create`] would
    /// write, [`Durability::Scratch`] (unless set otherwise) and an
    /// XXH3-128 digest ([`DigestKind::Xxh3`]), for files that only
    /// landshark reads back and that are verified before they are (against
    /// a `*.xxh128` manifest).
    pub fn create_scratch(
        path: &Path,
        fields: &[Field],
        metadata: &[(String, String)],
        overwrite: bool,
    ) -> Result<Self, StoreError> {
        let writer = Self::start(path, fields, overwrite, DigestKind::Xxh3, |file, schema| {
            let writer =
                FileWriter::try_new(file, schema).map_err(|e| StoreError::write(path, e))?;
            Ok(Sink::Ipc(writer, metadata.to_vec()))
        })?;
        Ok(writer.with_durability(Durability::Scratch))
    }

    /// The temporary beside `path`, hashed with `digest`, with the encoder
    /// `sink` makes on it.
    fn start(
        path: &Path,
        fields: &[Field],
        overwrite: bool,
        digest: DigestKind,
        sink: impl FnOnce(AtomicWriter, &SchemaRef) -> Result<Sink, StoreError>,
    ) -> Result<Self, StoreError> {
        let mut file = AtomicFile::create_with_digest(path, overwrite, digest)?;
        let schema = schema(fields);
        let writer = sink(file.take_writer()?, &schema)?;
        Ok(Self {
            fields: fields.to_vec(),
            schema,
            writer,
            file,
            rows: 0,
        })
    }

    /// Sets how [`TableWriter::finish`] syncs the file
    /// ([`Durability::Synced`] unless set).
    pub fn with_durability(mut self, durability: Durability) -> Self {
        self.file.set_durability(durability);
        self
    }

    /// Writes one row group; columns in the order of the fields (taken,
    /// so that their buffers become the batch's without a copy).
    pub fn write(&mut self, columns: Vec<Values>) -> Result<(), StoreError> {
        let path = self.file.dest().to_path_buf();
        if columns.len() != self.fields.len() {
            return Err(StoreError::schema(
                &path,
                format!(
                    "{} columns given, {} expected",
                    columns.len(),
                    self.fields.len()
                ),
            ));
        }
        for (c, f) in columns.iter().zip(&self.fields) {
            if c.kind() != f.kind {
                return Err(StoreError::schema(
                    &path,
                    format!("column {} has the wrong type", f.name),
                ));
            }
        }
        self.write_arrays(columns.into_iter().map(Values::into_array).collect())
    }

    /// Writes one row group made of `rows` of the table `def`, whose
    /// fields this writer was created with; text columns go straight from
    /// the rows into the file's arrays ([`crate::ColumnDef::array`]).
    pub fn write_rows<R>(
        &mut self,
        def: &crate::TableDef<R>,
        rows: &[R],
    ) -> Result<(), StoreError> {
        if !def
            .columns
            .iter()
            .map(crate::ColumnDef::field)
            .eq(self.fields.iter().copied())
        {
            return Err(StoreError::schema(
                self.file.dest(),
                format!(
                    "the rows are of table {}, whose columns are not the ones this file was created with",
                    def.file
                ),
            ));
        }
        self.write_arrays(def.arrays(rows))
    }

    /// Writes one row group of arrays that match the fields.
    fn write_arrays(&mut self, arrays: Vec<ArrayRef>) -> Result<(), StoreError> {
        let batch = RecordBatch::try_new(self.schema.clone(), arrays)
            .map_err(|e| StoreError::schema(self.file.dest(), e.to_string()))?;
        self.write_batch(&batch)?;
        self.end_row_group()
    }

    /// Rows written so far.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Writes the footer and moves the file into place; returns the digest
    /// (hex) of the file: SHA-256, or XXH3-128 for a scratch table.
    pub fn finish(self) -> Result<String, StoreError> {
        let path = self.file.dest().to_path_buf();
        let inner = match self.writer {
            Sink::Parquet(w) => w.into_inner().map_err(|e| StoreError::write(&path, e))?,
            Sink::Ipc(mut w, metadata) => {
                for (k, v) in metadata {
                    w.write_metadata(k, v);
                }
                w.write_metadata(ROWS_KEY, self.rows.to_string());
                w.into_inner().map_err(|e| StoreError::write(&path, e))?
            }
        };
        self.file.commit_writer(inner)
    }
}

/// Reads a whole table, checking that it has (at least) the given columns.
pub fn read_table(path: &Path, expected: &[Field]) -> Result<Table, StoreError> {
    let mut whole: Option<Table> = None;
    for_each_row_group(path, expected, |part| {
        match &mut whole {
            None => whole = Some(part),
            Some(t) => {
                for (c, p) in t.columns.iter_mut().zip(part.columns) {
                    c.values.extend(p.values);
                }
                t.row_groups += 1;
            }
        }
        Ok(())
    })?;
    match whole {
        Some(t) => Ok(t),
        None => Ok(Table {
            metadata: read_metadata(path)?,
            columns: expected
                .iter()
                .map(|f| Column {
                    name: f.name.to_string(),
                    values: Values::empty(f.kind),
                })
                .collect(),
            row_groups: 0,
        }),
    }
}

/// An opened Parquet file: the footer is read once and shared by every
/// row-group reader made from it.
struct Opened {
    file: File,
    meta: ArrowReaderMetadata,
}

impl Opened {
    fn new(path: &Path, file: File) -> Result<Self, StoreError> {
        let meta = ArrowReaderMetadata::load(&file, ArrowReaderOptions::new())
            .map_err(|e| StoreError::parquet(path, e))?;
        Ok(Self { file, meta })
    }

    fn key_values(&self) -> BTreeMap<String, String> {
        key_values(self.meta.metadata().file_metadata())
    }

    fn row_groups(&self) -> usize {
        self.meta.metadata().num_row_groups()
    }

    /// The batches of row group `rg` (one batch: the size of the group),
    /// decoding only the root columns `columns` (all when `None`).
    fn row_group(
        &self,
        path: &Path,
        rg: usize,
        columns: Option<&[usize]>,
    ) -> Result<parquet::arrow::arrow_reader::ParquetRecordBatchReader, StoreError> {
        let rows = self.meta.metadata().row_group(rg).num_rows().max(1) as usize;
        let file = self.file.try_clone().map_err(|e| StoreError::io(path, e))?;
        let mut b = ParquetRecordBatchReaderBuilder::new_with_metadata(file, self.meta.clone())
            .with_row_groups(vec![rg])
            .with_batch_size(rows);
        if let Some(c) = columns {
            let mask = ProjectionMask::roots(self.meta.parquet_schema(), c.iter().copied());
            b = b.with_projection(mask);
        }
        b.build().map_err(|e| StoreError::parquet(path, e))
    }
}

fn key_values(fm: &parquet::file::metadata::FileMetaData) -> BTreeMap<String, String> {
    fm.key_value_metadata()
        .map(|kvs| {
            kvs.iter()
                .map(|kv| (kv.key.clone(), kv.value.clone().unwrap_or_default()))
                .collect()
        })
        .unwrap_or_default()
}

/// A scratch table opened for reading: its footer read, its batches still
/// on disk.
type ScratchReader = FileReader<std::io::BufReader<File>>;

/// A table file opened once for reading, in the format its first bytes
/// say.
enum OpenedTable {
    Parquet(Opened),
    Scratch(ScratchReader),
}

impl OpenedTable {
    /// Opens `path`; a file too short to hold either magic is refused as
    /// such (no table, Parquet or Arrow IPC, is that short).
    fn new(path: &Path) -> Result<Self, StoreError> {
        use std::io::{Read, Seek};
        let mut file = File::open(path).map_err(|e| StoreError::io(path, e))?;
        let mut magic = [0u8; IPC_MAGIC.len()];
        let scratch = match file.read_exact(&mut magic) {
            Ok(()) => &magic == IPC_MAGIC,
            Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => {
                let len = file.metadata().map_or(0, |m| m.len());
                let (path, message) = (
                    path.to_path_buf(),
                    format!("{len} bytes: too short for any table, empty or cut short"),
                );
                // Named by what the file is meant to be.
                return Err(if path.extension().is_some_and(|x| x == "arrow") {
                    StoreError::Ipc { path, message }
                } else {
                    StoreError::Parquet { path, message }
                });
            }
            Err(e) => return Err(StoreError::io(path, e)),
        };
        file.rewind().map_err(|e| StoreError::io(path, e))?;
        if scratch {
            let reader =
                FileReader::try_new_buffered(file, None).map_err(|e| StoreError::ipc(path, e))?;
            Ok(OpenedTable::Scratch(reader))
        } else {
            Ok(OpenedTable::Parquet(Opened::new(path, file)?))
        }
    }
}

/// A scratch table's footer: its metadata and its row count.
fn scratch_footer(
    path: &Path,
    reader: &ScratchReader,
) -> Result<(BTreeMap<String, String>, usize), StoreError> {
    let mut md: BTreeMap<String, String> = reader
        .custom_metadata()
        .iter()
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect();
    let rows = md
        .remove(ROWS_KEY)
        .and_then(|v| v.parse().ok())
        .ok_or_else(|| StoreError::ipc(path, "its footer has no row count"))?;
    Ok((md, rows))
}

/// The position in `schema` of each of the `expected` columns, or the
/// first one missing, named.
fn column_indices(
    path: &Path,
    schema: &Schema,
    expected: &[Field],
) -> Result<Vec<usize>, StoreError> {
    expected
        .iter()
        .map(|field| {
            schema.index_of(field.name).map_err(|_| {
                StoreError::schema(
                    path,
                    format!(
                        "missing column `{}`; was it written by landshark?",
                        field.name
                    ),
                )
            })
        })
        .collect()
}

/// Appends the columns at `position` of `batch` to `columns`.
fn append_batch(
    path: &Path,
    columns: &mut [Column],
    position: &[usize],
    batch: &RecordBatch,
) -> Result<(), StoreError> {
    for (c, &i) in columns.iter_mut().zip(position) {
        c.values
            .append_array(batch.column(i).as_ref())
            .ok_or_else(|| {
                StoreError::schema(path, format!("column `{}` has an unexpected type", c.name))
            })?;
    }
    Ok(())
}

/// Empty columns of the `expected` fields.
fn empty_columns(expected: &[Field]) -> Vec<Column> {
    expected
        .iter()
        .map(|field| Column {
            name: field.name.to_string(),
            values: Values::empty(field.kind),
        })
        .collect()
}

/// Streams a table one row group at a time (each handed over as a small
/// [`Table`] with the file's metadata), so that memory stays bounded by a
/// row group whatever the size of the file. Only the `expected` columns are
/// decoded.
pub fn for_each_row_group(
    path: &Path,
    expected: &[Field],
    mut f: impl FnMut(Table) -> Result<(), StoreError>,
) -> Result<(), StoreError> {
    let opened = match OpenedTable::new(path)? {
        OpenedTable::Parquet(opened) => opened,
        OpenedTable::Scratch(reader) => {
            let (metadata, _) = scratch_footer(path, &reader)?;
            let position = column_indices(path, &reader.schema(), expected)?;
            for batch in reader {
                let batch = batch.map_err(|e| StoreError::ipc(path, e))?;
                let mut columns = empty_columns(expected);
                append_batch(path, &mut columns, &position, &batch)?;
                f(Table {
                    metadata: metadata.clone(),
                    columns,
                    row_groups: 1,
                })?;
            }
            return Ok(());
        }
    };
    let metadata = opened.key_values();
    let index = column_indices(path, opened.meta.schema(), expected)?;
    // The projection keeps the file's column order; map each wanted column
    // to its place among the decoded ones.
    let mut sorted = index.clone();
    sorted.sort_unstable();
    sorted.dedup();
    let position: Vec<usize> = index
        .iter()
        .map(|i| sorted.binary_search(i).unwrap_or(0))
        .collect();
    for rg in 0..opened.row_groups() {
        let reader = opened.row_group(path, rg, Some(&sorted))?;
        let mut columns = empty_columns(expected);
        for batch in reader {
            let batch = batch.map_err(|e| StoreError::parquet(path, e))?;
            append_batch(path, &mut columns, &position, &batch)?;
        }
        f(Table {
            metadata: metadata.clone(),
            columns,
            row_groups: 1,
        })?;
    }
    Ok(())
}

/// What [`for_each_input_batch`] hands on: a batch, or the end of an input
/// row group.
enum Input {
    Batch(RecordBatch),
    RowGroupEnd,
}

/// Decoded items in flight between [`for_each_input_batch`]'s reader and
/// its consumer: a few row groups, so memory stays bounded.
const ITEMS_IN_FLIGHT: usize = 4;

/// Reads `inputs` in order, row group by row group, and hands each record
/// batch (typed to `schema`) and each row-group end to `f`. An input whose
/// columns differ from `fields` is refused by name. The inputs are decoded
/// on a thread of their own while `f` runs (an assembly's encoder), so the
/// two take turns on two cores instead of one; on the calling thread alone
/// when the rayon pool has one thread (`--threads 1` asks for one core).
fn for_each_input_batch(
    inputs: &[std::path::PathBuf],
    fields: &[Field],
    schema: &SchemaRef,
    f: &mut dyn FnMut(Input) -> Result<(), StoreError>,
) -> Result<(), StoreError> {
    if rayon::current_num_threads() < 2 {
        return decode_inputs(inputs, fields, schema, f);
    }
    std::thread::scope(|scope| {
        let (tx, rx) = std::sync::mpsc::sync_channel(ITEMS_IN_FLIGHT);
        let reader = scope.spawn(move || {
            // A failed send means the consumer stopped (its error wins).
            let _ = decode_inputs(inputs, fields, schema, &mut |item| {
                tx.send(Ok(item))
                    .map_err(|_| StoreError::schema(&inputs[0], "the assembly stopped reading"))
            })
            .map_err(|e| tx.send(Err(e)));
        });
        let mut outcome = Ok(());
        for item in &rx {
            if let Err(e) = item.and_then(&mut *f) {
                outcome = Err(e);
                break;
            }
        }
        drop(rx);
        if let Err(p) = reader.join() {
            std::panic::resume_unwind(p);
        }
        outcome
    })
}

/// The decoding of [`for_each_input_batch`], on the calling thread.
fn decode_inputs(
    inputs: &[std::path::PathBuf],
    fields: &[Field],
    schema: &SchemaRef,
    f: &mut dyn FnMut(Input) -> Result<(), StoreError>,
) -> Result<(), StoreError> {
    // An input with other columns is refused; each of its batches is
    // retyped to `schema`.
    let check = |input: &Path, file_schema: &Schema| {
        if file_schema.fields().len() != schema.fields().len()
            || fields.iter().any(|f| file_schema.index_of(f.name).is_err())
        {
            return Err(StoreError::schema(
                input,
                "its columns differ from the other inputs",
            ));
        }
        Ok(())
    };
    let typed = |input: &Path, batch: RecordBatch| {
        RecordBatch::try_new(schema.clone(), batch.columns().to_vec())
            .map_err(|e| StoreError::schema(input, e.to_string()))
    };
    for input in inputs {
        match OpenedTable::new(input)? {
            OpenedTable::Scratch(reader) => {
                check(input, &reader.schema())?;
                // One record batch per row group.
                for batch in reader {
                    let batch = batch.map_err(|e| StoreError::ipc(input, e))?;
                    f(Input::Batch(typed(input, batch)?))?;
                    f(Input::RowGroupEnd)?;
                }
            }
            OpenedTable::Parquet(opened) => {
                check(input, opened.meta.schema())?;
                for rg in 0..opened.row_groups() {
                    for batch in opened.row_group(input, rg, None)? {
                        let batch = batch.map_err(|e| StoreError::parquet(input, e))?;
                        f(Input::Batch(typed(input, batch)?))?;
                    }
                    f(Input::RowGroupEnd)?;
                }
            }
        }
    }
    Ok(())
}

impl TableWriter {
    /// Writes `batch` into the current row group.
    fn write_batch(&mut self, batch: &RecordBatch) -> Result<(), StoreError> {
        self.rows += batch.num_rows();
        match &mut self.writer {
            Sink::Parquet(w) => w
                .write(&self.schema, batch)
                .map_err(|e| StoreError::write(self.file.dest(), e)),
            Sink::Ipc(w, _) => w
                .write(batch)
                .map_err(|e| StoreError::write(self.file.dest(), e)),
        }
    }

    /// Ends the current row group (in a scratch table every batch is one).
    fn end_row_group(&mut self) -> Result<(), StoreError> {
        match &mut self.writer {
            Sink::Parquet(w) => {
                w.end_row_group()
                    .map_err(|e| StoreError::write(self.file.dest(), e))?;
                // The row group is in the file (bar the last 64 KiB, still
                // buffered): the disk can take it while the next one is
                // encoded.
                self.file.sync_in_background();
                Ok(())
            }
            Sink::Ipc(..) => Ok(()),
        }
    }
}

/// Concatenates Parquet files written by [`TableWriter`] with the same
/// columns into `output`, with new footer metadata. Every `group`
/// consecutive input row groups (counted across all inputs) become one
/// output row group, so the layout depends only on the sequence of input
/// row groups, not on how they are spread over files. Rows are copied as
/// read, so the result is the same bytes as writing them directly.
pub fn concat(
    inputs: &[std::path::PathBuf],
    output: &Path,
    fields: &[Field],
    metadata: &[(String, String)],
    overwrite: bool,
    group: usize,
    after_group: &mut dyn FnMut(),
) -> Result<Written, StoreError> {
    let group = group.max(1);
    let mut pending = 0usize;
    let mut writer = TableWriter::create(output, fields, metadata, overwrite)?;
    let schema = writer.schema.clone();
    for_each_input_batch(inputs, fields, &schema, &mut |item| match item {
        Input::Batch(batch) => writer.write_batch(&batch),
        Input::RowGroupEnd => {
            pending += 1;
            if pending == group {
                writer.end_row_group()?;
                pending = 0;
                after_group();
            }
            Ok(())
        }
    })?;
    if pending > 0 {
        writer.end_row_group()?;
        after_group();
    }
    let rows = writer.rows;
    let sha256 = writer.finish()?;
    Ok(Written { rows, sha256 })
}

/// Concatenates Parquet files written by [`TableWriter`] with the same
/// columns into `output`, regrouping their rows: the output is written as
/// batches of exactly `batch_rows` rows (the last may be shorter),
/// `batches_per_group` batches to a row group, whatever the row groups and
/// files the rows came in. The bytes of the output therefore depend only
/// on the rows, the metadata and the two sizes: rows computed in any split
/// give the same file. `after_group` is called after each row group.
pub fn concat_regrouped(
    inputs: &[std::path::PathBuf],
    output: &Path,
    fields: &[Field],
    metadata: &[(String, String)],
    overwrite: bool,
    (batch_rows, batches_per_group): (usize, usize),
    after_group: &mut dyn FnMut(),
) -> Result<Written, StoreError> {
    let (batch_rows, per_group) = (batch_rows.max(1), batches_per_group.max(1));
    let mut writer = TableWriter::create(output, fields, metadata, overwrite)?;
    let schema = writer.schema.clone();
    let mut pending: Vec<RecordBatch> = Vec::new();
    let mut pending_rows = 0usize;
    let mut in_group = 0usize;
    // Writes the pending slices as one batch; ends a row group every
    // `per_group` batches.
    let mut emit = |writer: &mut TableWriter,
                    pending: &mut Vec<RecordBatch>,
                    after_group: &mut dyn FnMut()|
     -> Result<(), StoreError> {
        // One slice (a chunk is one batch of the output) is written as it
        // is: concatenating it would only copy it.
        let batch = match pending.as_slice() {
            [one] => one.clone(),
            _ => arrow_select::concat::concat_batches(&writer.schema, pending.iter())
                .map_err(|e| StoreError::schema(output, e.to_string()))?,
        };
        pending.clear();
        writer.write_batch(&batch)?;
        in_group += 1;
        if in_group == per_group {
            writer.end_row_group()?;
            in_group = 0;
            after_group();
        }
        Ok(())
    };
    for_each_input_batch(inputs, fields, &schema, &mut |item| {
        let Input::Batch(mut batch) = item else {
            return Ok(()); // input row groups do not shape the output
        };
        while batch.num_rows() > 0 {
            let take = (batch_rows - pending_rows).min(batch.num_rows());
            pending.push(batch.slice(0, take));
            pending_rows += take;
            batch = batch.slice(take, batch.num_rows() - take);
            if pending_rows == batch_rows {
                emit(&mut writer, &mut pending, &mut *after_group)?;
                pending_rows = 0;
            }
        }
        Ok(())
    })?;
    if pending_rows > 0 {
        emit(&mut writer, &mut pending, after_group)?;
    }
    if in_group > 0 {
        writer.end_row_group()?;
        after_group();
    }
    let rows = writer.rows;
    let sha256 = writer.finish()?;
    Ok(Written { rows, sha256 })
}

/// A file written: its rows and SHA-256 (hex).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Written {
    /// Rows written.
    pub rows: usize,
    /// SHA-256 of the file, hex.
    pub sha256: String,
}

/// Reads only the footer: key-value metadata and the number of rows.
pub fn read_footer(path: &Path) -> Result<(BTreeMap<String, String>, usize), StoreError> {
    let opened = match OpenedTable::new(path)? {
        OpenedTable::Parquet(opened) => opened,
        OpenedTable::Scratch(reader) => return scratch_footer(path, &reader),
    };
    let fm = opened.meta.metadata().file_metadata();
    Ok((key_values(fm), fm.num_rows().max(0) as usize))
}

/// The names of a table's columns, in order (its schema, without reading
/// any data).
pub fn column_names(path: &Path) -> Result<Vec<String>, StoreError> {
    let names = |schema: &Schema| schema.fields().iter().map(|f| f.name().clone()).collect();
    Ok(match OpenedTable::new(path)? {
        OpenedTable::Parquet(opened) => names(opened.meta.schema()),
        OpenedTable::Scratch(reader) => names(&reader.schema()),
    })
}

/// Reads only the footer metadata.
pub fn read_metadata(path: &Path) -> Result<BTreeMap<String, String>, StoreError> {
    Ok(read_footer(path)?.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    const FIELDS: [Field; 4] = [
        Field::new("a", ColumnKind::F64),
        Field::new("b", ColumnKind::Str),
        Field::new("c", ColumnKind::OptF64),
        Field::new("d", ColumnKind::I64),
    ];

    fn cols(n: usize) -> Vec<Values> {
        vec![
            Values::F64((0..n).map(|i| i as f64 * 0.5).collect()),
            Values::Str((0..n).map(|i| format!("s{i}")).collect()),
            Values::OptF64((0..n).map(|i| (i % 2 == 0).then_some(i as f64)).collect()),
            Values::I64((0..n).map(|i| i as i64).collect()),
        ]
    }

    #[test]
    fn round_trip_with_metadata_and_row_groups() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.parquet");
        let md = vec![("k".to_string(), "v".to_string())];
        let mut w = TableWriter::create(&p, &FIELDS, &md, false).unwrap();
        w.write(cols(3)).unwrap();
        w.write(cols(2)).unwrap();
        w.finish().unwrap();
        let t = read_table(&p, &FIELDS).unwrap();
        assert_eq!(t.rows(), 5);
        assert_eq!(t.row_groups, 2);
        assert_eq!(t.metadata.get("k").map(String::as_str), Some("v"));
        assert_eq!(t.f64s("a").unwrap(), &[0.0, 0.5, 1.0, 0.0, 0.5]);
        assert_eq!(
            t.column("c"),
            Some(&Values::OptF64(vec![
                Some(0.0),
                None,
                Some(2.0),
                Some(0.0),
                None
            ]))
        );
    }

    #[test]
    fn same_input_same_bytes() {
        let dir = tempfile::tempdir().unwrap();
        let write = |name: &str| {
            let p = dir.path().join(name);
            let mut w = TableWriter::create(&p, &FIELDS, &[], false).unwrap();
            w.write(cols(100)).unwrap();
            w.finish().unwrap();
            std::fs::read(p).unwrap()
        };
        assert_eq!(write("x.parquet"), write("y.parquet"));
    }

    #[test]
    fn concat_equals_direct_write() {
        let dir = tempfile::tempdir().unwrap();
        let part = |name: &str, n: usize| {
            let p = dir.path().join(name);
            let mut w = TableWriter::create(&p, &FIELDS, &[], false).unwrap();
            w.write(cols(n)).unwrap();
            w.finish().unwrap();
            p
        };
        let a = part("a.parquet", 7);
        let b = part("b.parquet", 3);
        let md = vec![("k".to_string(), "v".to_string())];
        let joined = dir.path().join("j.parquet");
        assert_eq!(
            concat(
                &[a.clone(), b.clone()],
                &joined,
                &FIELDS,
                &md,
                false,
                1,
                &mut || ()
            )
            .unwrap()
            .rows,
            10
        );
        // Grouped: the two inputs' row groups become one.
        let grouped = dir.path().join("g.parquet");
        let mut groups = 0;
        let w = concat(&[a, b], &grouped, &FIELDS, &md, false, 2, &mut || {
            groups += 1;
        })
        .unwrap();
        assert_eq!(groups, 1);
        assert_eq!(w.sha256, crate::atomic::sha256_file(&grouped).unwrap());
        let t = read_table(&grouped, &FIELDS).unwrap();
        assert_eq!((t.rows(), t.row_groups), (10, 1));
        let direct = dir.path().join("d.parquet");
        let mut w = TableWriter::create(&direct, &FIELDS, &md, false).unwrap();
        w.write(cols(7)).unwrap();
        w.write(cols(3)).unwrap();
        w.finish().unwrap();
        assert_eq!(
            std::fs::read(joined).unwrap(),
            std::fs::read(direct).unwrap()
        );
    }

    #[test]
    fn columns_encoded_on_the_pool_are_the_bytes_of_arrow_writer() {
        // Row groups of several batches (the final assembly's), an empty
        // batch, an empty row group, and every thread count.
        let groups: [&[usize]; 5] = [&[5, 0, 7], &[], &[0], &[1], &[300, 300, 11]];
        let md = vec![("k".to_string(), "v".to_string())];
        let batch = |n: usize| {
            let arrays: Vec<ArrayRef> = cols(n).into_iter().map(Values::into_array).collect();
            RecordBatch::try_new(schema(&FIELDS), arrays).unwrap()
        };
        let mut plain = Vec::new();
        let mut w = ArrowWriter::try_new(
            &mut plain,
            with_metadata(&schema(&FIELDS), &md),
            Some(writer_properties(&FIELDS, &md)),
        )
        .unwrap();
        for g in groups {
            for &n in g {
                w.write(&batch(n)).unwrap();
            }
            w.flush().unwrap();
        }
        w.close().unwrap();
        let dir = tempfile::tempdir().unwrap();
        for threads in [1, 2, 3] {
            let p = dir.path().join(format!("t{threads}.parquet"));
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut t = TableWriter::create(&p, &FIELDS, &md, false).unwrap();
                for g in groups {
                    for &n in g {
                        t.write_batch(&batch(n)).unwrap();
                    }
                    t.end_row_group().unwrap();
                }
                t.finish().unwrap();
            });
            assert_eq!(std::fs::read(&p).unwrap(), plain, "{threads} threads");
        }
    }

    /// Writes `parts` (row counts, one row group each) at `p`, as Parquet
    /// or as a scratch table.
    fn table_at(p: &Path, parts: &[usize], md: &[(String, String)], scratch: bool) -> PathBuf {
        let mut w = if scratch {
            TableWriter::create_scratch(p, &FIELDS, md, false).unwrap()
        } else {
            TableWriter::create(p, &FIELDS, md, false).unwrap()
        };
        for &n in parts {
            w.write(cols(n)).unwrap();
        }
        w.finish().unwrap();
        p.to_path_buf()
    }

    #[test]
    fn a_scratch_table_reads_back_as_its_parquet_twin() {
        let dir = tempfile::tempdir().unwrap();
        let md = vec![("k".to_string(), "v".to_string())];
        let pq = table_at(&dir.path().join("t.parquet"), &[3, 2], &md, false);
        let ipc = table_at(&dir.path().join("t.arrow"), &[3, 2], &md, true);
        assert_eq!(&std::fs::read(&ipc).unwrap()[..6], IPC_MAGIC);
        // The same footer (the row count is the store's, not shown; the
        // Parquet writer adds its Arrow schema) ...
        let mut pq_footer = read_footer(&pq).unwrap();
        pq_footer.0.remove("ARROW:schema");
        assert_eq!(read_footer(&ipc).unwrap(), pq_footer);
        assert_eq!(pq_footer.1, 5);
        // ... and the same rows, row groups and metadata.
        let (a, b) = (
            read_table(&ipc, &FIELDS).unwrap(),
            read_table(&pq, &FIELDS).unwrap(),
        );
        assert_eq!((a.rows(), a.row_groups), (5, 2));
        assert_eq!(a.metadata, pq_footer.0);
        assert_eq!(b.metadata.get("k"), a.metadata.get("k"));
        for f in &FIELDS {
            assert_eq!(a.column(f.name), b.column(f.name), "{}", f.name);
        }
        let wanted = [FIELDS[3], FIELDS[1]];
        let mut got = Vec::new();
        for_each_row_group(&ipc, &wanted, |t| {
            got.push(t.column("d").cloned());
            Ok(())
        })
        .unwrap();
        assert_eq!(got.len(), 2);
    }

    #[test]
    fn joining_scratch_tables_gives_the_bytes_of_joining_parquet() {
        // What a sweep's assembly relies on: the results do not depend on
        // the format the chunks were saved in.
        let dir = tempfile::tempdir().unwrap();
        let md = vec![("k".to_string(), "v".to_string())];
        let inputs = |scratch: bool| {
            let ext = if scratch { "arrow" } else { "parquet" };
            vec![
                table_at(&dir.path().join(format!("a.{ext}")), &[7, 2], &[], scratch),
                table_at(&dir.path().join(format!("b.{ext}")), &[3], &[], scratch),
            ]
        };
        let (ipc, pq) = (inputs(true), inputs(false));
        for (name, regroup) in [("concat", false), ("regrouped", true)] {
            let join = |inputs: &[PathBuf], out: &str| {
                let out = dir.path().join(out);
                if regroup {
                    concat_regrouped(inputs, &out, &FIELDS, &md, false, (4, 2), &mut || ())
                        .unwrap();
                } else {
                    concat(inputs, &out, &FIELDS, &md, false, 2, &mut || ()).unwrap();
                }
                std::fs::read(out).unwrap()
            };
            let from_ipc = join(&ipc, &format!("{name}-ipc.parquet"));
            assert_eq!(from_ipc, join(&pq, &format!("{name}-pq.parquet")), "{name}");
            // A mix of the two formats, too.
            let mixed = [ipc[0].clone(), pq[1].clone()];
            assert_eq!(
                from_ipc,
                join(&mixed, &format!("{name}-mixed.parquet")),
                "{name}"
            );
        }
    }

    #[test]
    fn a_scratch_table_without_its_row_count_is_refused_by_name() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.arrow");
        let file = std::fs::File::create(&p).unwrap();
        let mut w = FileWriter::try_new(file, &schema(&FIELDS)).unwrap();
        w.finish().unwrap();
        let e = read_footer(&p).unwrap_err();
        assert!(
            matches!(&e, StoreError::Ipc { path, .. } if *path == p),
            "{e}"
        );
        assert!(e.to_string().contains("no row count"), "{e}");
        // A truncated one: the reader's own refusal, naming the file.
        let full = table_at(&dir.path().join("u.arrow"), &[3], &[], true);
        let bytes = std::fs::read(&full).unwrap();
        std::fs::write(&full, &bytes[..bytes.len() / 2]).unwrap();
        let e = read_footer(&full).unwrap_err();
        assert!(
            matches!(&e, StoreError::Ipc { path, .. } if *path == full),
            "{e}"
        );
    }

    #[test]
    fn a_projection_decodes_the_columns_asked_for_in_their_order() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.parquet");
        let mut w = TableWriter::create(&p, &FIELDS, &[], false).unwrap();
        w.write(cols(3)).unwrap();
        w.write(cols(4)).unwrap();
        w.finish().unwrap();
        let wanted = [FIELDS[3], FIELDS[0]];
        let mut groups = Vec::new();
        for_each_row_group(&p, &wanted, |t| {
            groups.push(t);
            Ok(())
        })
        .unwrap();
        assert_eq!(groups.len(), 2);
        assert_eq!(groups[1].columns.len(), 2);
        assert_eq!(groups[1].column("d"), Some(&Values::I64(vec![0, 1, 2, 3])));
        assert_eq!(groups[1].f64s("a").unwrap(), &[0.0, 0.5, 1.0, 1.5]);
        assert_eq!(groups[0].columns[0].name, "d");
    }

    #[test]
    fn regrouped_bytes_depend_on_the_rows_not_on_how_they_were_split() {
        let dir = tempfile::tempdir().unwrap();
        // Rows 0..n of `cols`, written as files of the given sizes.
        let all = cols(40);
        let slice = |v: &Values, r: std::ops::Range<usize>| match v {
            Values::F64(x) => Values::F64(x[r].to_vec()),
            Values::Str(x) => Values::Str(x[r].to_vec()),
            Values::OptF64(x) => Values::OptF64(x[r].to_vec()),
            Values::I64(x) => Values::I64(x[r].to_vec()),
            _ => unreachable!(),
        };
        let split = |tag: &str, sizes: &[usize]| {
            let mut at = 0;
            sizes
                .iter()
                .enumerate()
                .map(|(i, &n)| {
                    let p = dir.path().join(format!("{tag}-{i}.parquet"));
                    let mut w = TableWriter::create(&p, &FIELDS, &[], false).unwrap();
                    // Odd row groups inside the files too.
                    let mid = at + n / 2;
                    for r in [at..mid, mid..at + n] {
                        if !r.is_empty() {
                            let c: Vec<Values> = all.iter().map(|v| slice(v, r.clone())).collect();
                            w.write(c.clone()).unwrap();
                        }
                    }
                    w.finish().unwrap();
                    at += n;
                    p
                })
                .collect::<Vec<_>>()
        };
        let md = vec![("k".to_string(), "v".to_string())];
        let out = |tag: &str, inputs: &[std::path::PathBuf]| {
            let p = dir.path().join(format!("{tag}.parquet"));
            assert_eq!(
                concat_regrouped(inputs, &p, &FIELDS, &md, false, (6, 2), &mut || {})
                    .unwrap()
                    .rows,
                40
            );
            std::fs::read(p).unwrap()
        };
        let a = out("a", &split("x", &[6, 6, 6, 6, 6, 6, 4]));
        let b = out("b", &split("y", &[13, 1, 20, 6]));
        let c = out("c", &split("z", &[40]));
        assert_eq!(a, b);
        assert_eq!(a, c);
        // 40 rows in batches of 6, two to a group: groups of 12, 12, 12, 4.
        let t = read_table(&dir.path().join("b.parquet"), &FIELDS).unwrap();
        assert_eq!((t.rows(), t.row_groups), (40, 4));
        assert_eq!(t.column("d"), Some(&all[3]));
    }

    #[test]
    fn missing_columns_are_reported() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.parquet");
        let mut w = TableWriter::create(&p, &FIELDS[..1], &[], false).unwrap();
        w.write(cols(2)[..1].to_vec()).unwrap();
        w.finish().unwrap();
        let e = read_table(&p, &FIELDS).unwrap_err();
        assert!(e.to_string().contains("missing column `b`"), "{e}");
    }
}
