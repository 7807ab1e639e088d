//! The CSV files yana writes and reads (`metrics.csv`, `epochs.csv`, `eval.csv`, `selection.csv`,
//! `bench.csv`, ...), through the `csv` crate: fields are quoted where they need it (a model
//! called `a,b` stays one field), and a file appended to by a process that may be killed
//! never gets a row joined onto a half-written one.

use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

/// Why a CSV file could not be read or written. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum CsvError {
    /// Opening, reading, repairing or writing failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What failed.
        source: std::io::Error,
    },
    /// The contents are not CSV (or a record could not be written).
    #[error("{path}: {source}")]
    Csv {
        /// The file.
        path: PathBuf,
        /// What the parser said (with the line).
        source: csv::Error,
    },
    /// A column a reader needs is not in the header.
    #[error("{path}: no column `{column}` in its header")]
    NoColumn {
        /// The file.
        path: PathBuf,
        /// The column.
        column: String,
    },
}

/// A CSV file read whole: its header and its records.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CsvTable {
    /// The file it came from (for errors).
    pub path: PathBuf,
    /// The column names.
    pub header: Vec<String>,
    /// The records, each as long as the header or shorter (`flexible`: rows of an older
    /// format may lack trailing columns).
    pub rows: Vec<Vec<String>>,
}

impl CsvTable {
    /// The index of column `name`.
    pub fn column(&self, name: &str) -> Result<usize, CsvError> {
        self.header.iter().position(|h| h == name).ok_or_else(|| CsvError::NoColumn { path: self.path.clone(), column: name.to_string() })
    }

    /// The field of `row` in column `index`, or "" where the row is shorter.
    pub fn field<'a>(row: &'a [String], index: usize) -> &'a str {
        row.get(index).map_or("", String::as_str)
    }

    /// Each record as a map from column name to field.
    pub fn maps(&self) -> Vec<std::collections::HashMap<String, String>> {
        self.rows.iter().map(|r| self.header.iter().cloned().zip(r.iter().cloned()).collect()).collect()
    }
}

/// Reads `path` whole (header first).
pub fn read(path: &Path) -> Result<CsvTable, CsvError> {
    let file = File::open(path).map_err(|source| CsvError::Io { path: path.to_path_buf(), source })?;
    read_from(file, path)
}

/// Reads CSV text whole (header first); `path` names it in errors.
pub fn read_from(input: impl Read, path: &Path) -> Result<CsvTable, CsvError> {
    let mut r = csv::ReaderBuilder::new().flexible(true).has_headers(true).from_reader(input);
    let csv_err = |source| CsvError::Csv { path: path.to_path_buf(), source };
    let header = r.headers().map_err(csv_err)?.iter().map(str::to_string).collect();
    let mut rows = Vec::new();
    for rec in r.records() {
        rows.push(rec.map_err(csv_err)?.iter().map(str::to_string).collect());
    }
    Ok(CsvTable { path: path.to_path_buf(), header, rows })
}

/// CSV text of `header` and `rows`, quoted where needed.
pub fn to_string<R, F>(header: &[&str], rows: R) -> String
where
    R: IntoIterator<Item = Vec<F>>,
    F: AsRef<str>,
{
    let mut w = csv::WriterBuilder::new().flexible(true).from_writer(Vec::new());
    // Writing into memory cannot fail.
    let _ = w.write_record(header);
    for r in rows {
        let _ = w.write_record(r.iter().map(AsRef::as_ref));
    }
    String::from_utf8(w.into_inner().unwrap_or_default()).unwrap_or_default()
}

/// A CSV file open for appending records.
pub struct Appender {
    path: PathBuf,
    out: csv::Writer<File>,
    header: Vec<String>,
}

impl Appender {
    /// Opens `path` for appending, creating it with `header` if it is missing or empty. A
    /// file whose last line was cut short (its writer was killed mid-row) loses that partial
    /// line first, so the next record starts a line of its own. An existing file keeps its
    /// own header ([`Appender::header`]), which may be an older format's.
    pub fn open(path: &Path, header: &[&str]) -> Result<Self, CsvError> {
        let io = |source| CsvError::Io { path: path.to_path_buf(), source };
        let mut file = std::fs::OpenOptions::new().create(true).read(true).append(true).open(path).map_err(io)?;
        drop_torn_line(&mut file).map_err(io)?;
        let len = file.metadata().map_err(io)?.len();
        // The header alone: the records of a long run's file are not read again at each open.
        let existing = if len > 0 {
            file.seek(SeekFrom::Start(0)).map_err(io)?;
            let mut r = csv::ReaderBuilder::new().flexible(true).has_headers(true).from_reader(&mut file);
            let h = r.headers().map_err(|source| CsvError::Csv { path: path.to_path_buf(), source })?;
            Some(h.iter().map(str::to_string).collect())
        } else {
            None
        };
        let mut out = csv::WriterBuilder::new().flexible(true).from_writer(file);
        let header = match existing {
            Some(h) => h,
            None => {
                out.write_record(header).map_err(|source| CsvError::Csv { path: path.to_path_buf(), source })?;
                out.flush().map_err(io)?;
                header.iter().map(|h| h.to_string()).collect()
            }
        };
        Ok(Self { path: path.to_path_buf(), out, header })
    }

    /// The file's header (the one it already had, or the one given to [`Appender::open`]).
    pub fn header(&self) -> &[String] {
        &self.header
    }

    /// Appends one record (buffered until [`Appender::flush`]).
    pub fn write<I, F>(&mut self, fields: I) -> Result<(), CsvError>
    where
        I: IntoIterator<Item = F>,
        F: AsRef<[u8]>,
    {
        self.out.write_record(fields).map_err(|source| CsvError::Csv { path: self.path.clone(), source })
    }

    /// Writes buffered records to the file.
    pub fn flush(&mut self) -> Result<(), CsvError> {
        self.out.flush().map_err(|source| CsvError::Io { path: self.path.clone(), source })
    }
}

/// Truncates `file` after its last newline if it does not end with one.
fn drop_torn_line(file: &mut File) -> std::io::Result<()> {
    let len = file.metadata()?.len();
    if len == 0 {
        return Ok(());
    }
    let mut last = [0u8; 1];
    file.seek(SeekFrom::Start(len - 1))?;
    file.read_exact(&mut last)?;
    if last[0] == b'\n' {
        return Ok(());
    }
    // Find the last newline, reading backwards in blocks.
    let mut end = len;
    let mut keep = 0;
    let mut buf = vec![0u8; 64 * 1024];
    while end > 0 {
        let start = end.saturating_sub(buf.len() as u64);
        let n = (end - start) as usize;
        file.seek(SeekFrom::Start(start))?;
        file.read_exact(&mut buf[..n])?;
        if let Some(i) = buf[..n].iter().rposition(|&b| b == b'\n') {
            keep = start + i as u64 + 1;
            break;
        }
        end = start;
    }
    file.set_len(keep)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("yana-csv-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("dir");
        dir.join("t.csv")
    }

    #[test]
    fn fields_with_commas_and_quotes_survive_a_round_trip() {
        let text = to_string(&["method", "value"], [vec!["a,b", "1"], vec!["say \"hi\"", "2"]]);
        assert_eq!(text, "method,value\n\"a,b\",1\n\"say \"\"hi\"\"\",2\n");
        let t = read_from(text.as_bytes(), Path::new("mem.csv")).expect("parse");
        assert_eq!(t.rows, [vec!["a,b".to_string(), "1".into()], vec!["say \"hi\"".into(), "2".into()]]);
        assert_eq!(t.column("value").expect("column"), 1);
        assert!(t.column("nope").expect_err("missing").to_string().contains("mem.csv: no column `nope`"));
    }

    #[test]
    fn an_appender_after_a_kill_mid_row_never_joins_the_torn_row() {
        let path = temp("torn");
        let mut a = Appender::open(&path, &["x", "name"]).expect("open");
        a.write(["1", "a"]).expect("write");
        a.flush().expect("flush");
        drop(a);
        // A writer killed mid-row leaves a line without its newline.
        std::fs::write(&path, std::fs::read_to_string(&path).expect("read") + "2,partial-na").expect("tear");
        let mut a = Appender::open(&path, &["x", "name"]).expect("reopen");
        a.write(["3", "c,d"]).expect("write");
        a.flush().expect("flush");
        assert_eq!(std::fs::read_to_string(&path).expect("read"), "x,name\n1,a\n3,\"c,d\"\n");
        assert_eq!(read(&path).expect("read").rows.len(), 2);
    }

    #[test]
    fn an_existing_file_keeps_its_header_and_a_torn_header_is_rewritten() {
        let path = temp("header");
        std::fs::write(&path, "old,format\n1,2\n").expect("write");
        let a = Appender::open(&path, &["new", "format", "status"]).expect("open");
        assert_eq!(a.header(), ["old", "format"]);
        drop(a);
        std::fs::write(&path, "new,for").expect("torn header");
        let mut a = Appender::open(&path, &["new", "format"]).expect("open");
        a.write(["1", "2"]).expect("write");
        a.flush().expect("flush");
        assert_eq!(std::fs::read_to_string(&path).expect("read"), "new,format\n1,2\n");
    }
}
