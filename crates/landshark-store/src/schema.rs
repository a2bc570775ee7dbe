//! One definition per table: every column's name, type, unit, meaning and
//! how its value is read off a result row, side by side.
//!
//! A [`TableDef`] is the single source of a table's layout. The writer's
//! [`Field`]s (hence the Arrow schema), the columns of a row group, the
//! footer's description and the Markdown reference (docs/SCHEMA.md) are all
//! generated from it, so a column cannot be written under another column's
//! name: its name and the function that computes it are one entry.

use std::sync::Arc;

use arrow_array::{ArrayRef, StringArray};

use crate::table::{ColumnKind, Field, Values};

/// How a column's value is read off one row of type `R`; the variant fixes
/// the column's type.
pub enum Extract<R> {
    /// A number that is always present.
    F64(fn(&R) -> f64),
    /// A number that may be missing (null).
    OptF64(fn(&R) -> Option<f64>),
    /// An integer that is always present.
    I64(fn(&R) -> i64),
    /// An integer that may be missing (null).
    OptI64(fn(&R) -> Option<i64>),
    /// Text, borrowed from the row or static: a label costs no allocation
    /// per row when a table is written (`TableWriter::write_rows`).
    Str(for<'a> fn(&'a R) -> &'a str),
    /// A boolean.
    Bool(fn(&R) -> bool),
}

/// One column: its name, unit, meaning and value.
pub struct ColumnDef<R> {
    /// Column name in the file.
    pub name: &'static str,
    /// Physical unit (`"rad"`, `"m"`, ...); `""` for a dimensionless number,
    /// a count, a label or a flag.
    pub unit: &'static str,
    /// What the value means and how it is computed from the result.
    pub description: &'static str,
    /// The value of one row.
    pub value: Extract<R>,
}

impl<R> ColumnDef<R> {
    /// The column's storage type.
    pub const fn kind(&self) -> ColumnKind {
        match self.value {
            Extract::F64(_) => ColumnKind::F64,
            Extract::OptF64(_) => ColumnKind::OptF64,
            Extract::I64(_) => ColumnKind::I64,
            Extract::OptI64(_) => ColumnKind::OptI64,
            Extract::Str(_) => ColumnKind::Str,
            Extract::Bool(_) => ColumnKind::Bool,
        }
    }

    /// The column as the writer's [`Field`], unit and description included.
    pub const fn field(&self) -> Field {
        Field::described(self.name, self.kind(), self.unit, self.description)
    }

    /// The column's values over `rows`.
    pub fn values(&self, rows: &[R]) -> Values {
        match self.value {
            Extract::F64(f) => Values::F64(rows.iter().map(f).collect()),
            Extract::OptF64(f) => Values::OptF64(rows.iter().map(f).collect()),
            Extract::I64(f) => Values::I64(rows.iter().map(f).collect()),
            Extract::OptI64(f) => Values::OptI64(rows.iter().map(f).collect()),
            Extract::Str(f) => Values::Str(rows.iter().map(|r| f(r).to_owned()).collect()),
            Extract::Bool(f) => Values::Bool(rows.iter().map(f).collect()),
        }
    }

    /// The column over `rows` as an Arrow array, the writer's form: text
    /// goes straight into the array's buffer rather than through a
    /// `String` per row (two fifths of a sweep chunk's writing were those
    /// allocations and copies; docs/BENCHMARKS.md, twelfth pass).
    pub fn array(&self, rows: &[R]) -> ArrayRef {
        match self.value {
            Extract::Str(f) => Arc::new(StringArray::from_iter_values(rows.iter().map(f))),
            _ => self.values(rows).into_array(),
        }
    }
}

/// A table: what one row is, notes, and its columns in file order.
pub struct TableDef<R: 'static> {
    /// The file (or family of files) the table is written to.
    pub file: &'static str,
    /// What one row is.
    pub row: &'static str,
    /// Notes that concern several columns (Markdown).
    pub notes: &'static str,
    /// The columns, in file order.
    pub columns: &'static [ColumnDef<R>],
}

impl<R> TableDef<R> {
    /// The writer's fields, in file order.
    pub fn fields(&self) -> Vec<Field> {
        self.columns.iter().map(ColumnDef::field).collect()
    }

    /// The columns of a row group made of `rows`, in file order.
    pub fn columns(&self, rows: &[R]) -> Vec<Values> {
        self.columns.iter().map(|c| c.values(rows)).collect()
    }

    /// The columns of a row group made of `rows` as Arrow arrays, in file
    /// order (what [`crate::TableWriter::write_rows`] writes).
    pub fn arrays(&self, rows: &[R]) -> Vec<ArrayRef> {
        self.columns.iter().map(|c| c.array(rows)).collect()
    }

    /// Column names, in file order.
    pub fn names(&self) -> Vec<&'static str> {
        self.columns.iter().map(|c| c.name).collect()
    }

    /// The column called `name`.
    pub fn column(&self, name: &str) -> Option<&ColumnDef<R>> {
        self.columns.iter().find(|c| c.name == name)
    }

    /// The footer's plain-text description: what a row is, the notes, then
    /// every column with its type, unit and meaning.
    pub fn footer_description(&self) -> String {
        let mut out = format!("{}: one row per {}.", self.file, self.row);
        if !self.notes.is_empty() {
            out.push_str("\n\n");
            out.push_str(self.notes.trim());
            out.push('\n');
        }
        for c in self.columns {
            out.push_str(&format!(
                "\n{} ({}{}): {}",
                c.name,
                type_name(c.kind()),
                unit_suffix(c.unit),
                c.description
            ));
        }
        out
    }

    /// The table as a Markdown section (a heading, the notes and a table of
    /// columns).
    pub fn markdown(&self) -> String {
        let mut out = format!("## `{}`\n\nOne row per {}.\n\n", self.file, self.row);
        if !self.notes.is_empty() {
            out.push_str(self.notes.trim());
            out.push_str("\n\n");
        }
        out.push_str("| column | type | unit | meaning |\n|---|---|---|---|\n");
        for c in self.columns {
            out.push_str(&format!(
                "| `{}` | {} | {} | {} |\n",
                c.name,
                type_name(c.kind()),
                if c.unit.is_empty() { "-" } else { c.unit },
                c.description.replace('|', "\\|")
            ));
        }
        out
    }
}

/// The type of a column as a reader sees it (Arrow / pandas words).
pub fn type_name(kind: ColumnKind) -> &'static str {
    match kind {
        ColumnKind::F64 => "float64",
        ColumnKind::OptF64 => "float64 (nullable)",
        ColumnKind::I64 => "int64",
        ColumnKind::OptI64 => "int64 (nullable)",
        ColumnKind::Str => "string",
        ColumnKind::Bool => "bool",
    }
}

fn unit_suffix(unit: &str) -> String {
    if unit.is_empty() {
        String::new()
    } else {
        format!(", {unit}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Row {
        a: f64,
        b: Option<i64>,
        label: &'static str,
    }

    const TABLE: TableDef<Row> = TableDef {
        file: "t.parquet",
        row: "thing",
        notes: "",
        columns: &[
            ColumnDef {
                name: "a",
                unit: "m",
                description: "length",
                value: Extract::F64(|r| r.a),
            },
            ColumnDef {
                name: "b",
                unit: "",
                description: "count | maybe",
                value: Extract::OptI64(|r| r.b),
            },
            ColumnDef {
                name: "label",
                unit: "",
                description: "a label",
                value: Extract::Str(|r| r.label),
            },
        ],
    };

    #[test]
    fn columns_follow_the_definitions() {
        let rows = [
            Row {
                a: 1.5,
                b: None,
                label: "x",
            },
            Row {
                a: -2.0,
                b: Some(3),
                label: "y",
            },
        ];
        let cols = TABLE.columns(&rows);
        assert_eq!(cols[0], Values::F64(vec![1.5, -2.0]));
        assert_eq!(cols[1], Values::OptI64(vec![None, Some(3)]));
        assert_eq!(cols[2], Values::Str(vec!["x".into(), "y".into()]));
        let fields = TABLE.fields();
        assert_eq!(
            fields.iter().map(|f| f.kind).collect::<Vec<_>>(),
            [ColumnKind::F64, ColumnKind::OptI64, ColumnKind::Str]
        );
        assert_eq!(fields[0].unit, "m");
        assert_eq!(TABLE.names(), ["a", "b", "label"]);
    }

    #[test]
    fn written_files_carry_units_and_descriptions() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.parquet");
        let rows = [Row {
            a: 1.0,
            b: Some(2),
            label: "z",
        }];
        let mut w = crate::TableWriter::create(&path, &TABLE.fields(), &[], false).unwrap();
        w.write(TABLE.columns(&rows)).unwrap();
        w.finish().unwrap();
        let file = std::fs::File::open(&path).unwrap();
        let builder =
            parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(file).unwrap();
        let schema = builder.schema();
        let a = schema.field_with_name("a").unwrap().metadata();
        assert_eq!(a.get("unit").map(String::as_str), Some("m"));
        assert_eq!(a.get("description").map(String::as_str), Some("length"));
        // No unit: no key.
        let b = schema.field_with_name("b").unwrap().metadata();
        assert!(!b.contains_key("unit") && b.contains_key("description"));
    }

    /// The writer's direct path (text straight into the arrays) writes
    /// the bytes of the row-by-row columns, and refuses rows of a table
    /// the file was not created for.
    #[test]
    fn rows_written_directly_are_the_bytes_of_their_columns() {
        let dir = tempfile::tempdir().unwrap();
        let rows = [
            Row {
                a: 0.5,
                b: None,
                label: "first",
            },
            Row {
                a: 7.0,
                b: Some(-4),
                label: "",
            },
            Row {
                a: -1.0,
                b: Some(9),
                label: "last one",
            },
        ];
        let write = |name: &str, direct: bool| {
            let path = dir.path().join(name);
            let mut w = crate::TableWriter::create(&path, &TABLE.fields(), &[], false).unwrap();
            if direct {
                w.write_rows(&TABLE, &rows).unwrap();
            } else {
                w.write(TABLE.columns(&rows)).unwrap();
            }
            w.finish().unwrap();
            std::fs::read(path).unwrap()
        };
        assert_eq!(
            write("direct.parquet", true),
            write("columns.parquet", false)
        );
        let other: TableDef<Row> = TableDef {
            columns: &TABLE.columns[..2],
            ..TABLE
        };
        let path = dir.path().join("wrong.parquet");
        let mut w = crate::TableWriter::create(&path, &TABLE.fields(), &[], false).unwrap();
        let err = w.write_rows(&other, &rows).unwrap_err().to_string();
        assert!(
            err.contains("not the ones this file was created with"),
            "{err}"
        );
    }

    #[test]
    fn docs_name_every_column_with_type_and_unit() {
        let md = TABLE.markdown();
        assert!(md.contains("| `a` | float64 | m | length |"), "{md}");
        assert!(md.contains("| `b` | int64 (nullable) | - | count \\| maybe |"));
        let footer = TABLE.footer_description();
        assert!(footer.starts_with("t.parquet: one row per thing."));
        assert!(footer.contains("\na (float64, m): length"));
        assert!(footer.contains("\nlabel (string): a label"));
    }
}
