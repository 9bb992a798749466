//! A history's CSV file, written as the history grows: a flush appends the rows since the last
//! one, and a checkpoint keeps only how far the file had got. Neither costs the length of the
//! history, and a resume reads the rows back from the file.
//!
//! Numbers are written by the `csv` crate in their shortest form that reads back to the same
//! bits, so a history read back from its file is the one that was written.

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::ops::Deref;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{io_error, AppError};

/// Rows of `K` numbers, in memory for the summary and the plots, and in a CSV file.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct CsvLog<const K: usize> {
    /// Left out of checkpoints: a resume reads them back from the file.
    #[serde(skip)]
    rows: Vec<[f64; K]>,
    /// Rows already in the file, and the file's length with them (bytes).
    rows_written: usize,
    bytes_written: u64,
}

impl<const K: usize> Deref for CsvLog<K> {
    type Target = Vec<[f64; K]>;

    fn deref(&self) -> &Self::Target {
        &self.rows
    }
}

impl<const K: usize> CsvLog<K> {
    pub fn push(&mut self, row: [f64; K]) {
        self.rows.push(row);
    }
}

/// A log of rows none of which is in a file yet.
impl<const K: usize> FromIterator<[f64; K]> for CsvLog<K> {
    fn from_iter<I: IntoIterator<Item = [f64; K]>>(rows: I) -> Self {
        Self {
            rows: rows.into_iter().collect(),
            ..Self::default()
        }
    }
}

/// A history file: its name, its header and its log.
pub type Log<'a> = (String, Vec<String>, &'a mut dyn HistoryFile);
/// A history's files: what a history lists for [`flush_all`] and [`reload_all`].
pub type Logs<'a> = Vec<Log<'a>>;

/// A [`CsvLog`] of any row width.
pub trait HistoryFile {
    /// Appends the rows not yet in `path`; the first call creates it with `header`.
    fn flush(&mut self, path: &Path, header: &[String]) -> Result<(), AppError>;
    /// The rows a checkpoint left out, read back from `path`, cut to where the checkpoint had
    /// it: the rows a killed run appended after its checkpoint are dropped.
    fn reload(&mut self, path: &Path) -> Result<(), AppError>;
}

/// Appends each log's new rows to its file in `out`.
pub fn flush_all(out: &Path, logs: Logs) -> Result<(), AppError> {
    logs.into_iter()
        .try_for_each(|(name, header, log)| log.flush(&out.join(name), &header))
}

/// Reads each log's rows back from its file in `out`.
pub fn reload_all(out: &Path, logs: Logs) -> Result<(), AppError> {
    logs.into_iter()
        .try_for_each(|(name, _, log)| log.reload(&out.join(name)))
}

/// The header cells of a CSV file.
pub fn header(cells: &[&str]) -> Vec<String> {
    cells.iter().map(|c| c.to_string()).collect()
}

impl<const K: usize> HistoryFile for CsvLog<K> {
    fn flush(&mut self, path: &Path, header: &[String]) -> Result<(), AppError> {
        if self.bytes_written > 0 && self.rows_written == self.rows.len() {
            return Ok(());
        }
        let mut csv = csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(Vec::new());
        let encode = |e: csv::Error| AppError(format!("{}: cannot encode: {e}", path.display()));
        if self.bytes_written == 0 {
            csv.write_record(header).map_err(encode)?;
        }
        for row in &self.rows[self.rows_written..] {
            csv.serialize(row.as_slice()).map_err(encode)?;
        }
        let chunk = csv
            .into_inner()
            .map_err(|e| encode(e.into_error().into()))?;
        let mut file = if self.bytes_written == 0 {
            File::create(path)
        } else {
            OpenOptions::new().append(true).open(path)
        }
        .map_err(|e| io_error(path, "open", e))?;
        // One write: a killed run leaves whole rows.
        file.write_all(&chunk)
            .map_err(|e| io_error(path, "write", e))?;
        self.rows_written = self.rows.len();
        self.bytes_written += chunk.len() as u64;
        Ok(())
    }

    fn reload(&mut self, path: &Path) -> Result<(), AppError> {
        let damaged = |what: String| {
            AppError(format!(
                "{}: {what}; the run folder was changed since its checkpoint: run the scene again",
                path.display()
            ))
        };
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .open(path)
            .map_err(|e| io_error(path, "open", e))?;
        let length = file
            .metadata()
            .map_err(|e| io_error(path, "read", e))?
            .len();
        if length < self.bytes_written {
            return Err(damaged(format!(
                "{length} bytes, but the checkpoint wrote {}",
                self.bytes_written
            )));
        }
        file.set_len(self.bytes_written)
            .map_err(|e| io_error(path, "truncate", e))?;
        let rows: Result<Vec<Vec<f64>>, csv::Error> =
            csv::Reader::from_reader(file).deserialize().collect();
        self.rows = rows
            .map_err(|e| damaged(e.to_string()))?
            .into_iter()
            .map(|row| row.try_into())
            .collect::<Result<_, _>>()
            .map_err(|row: Vec<f64>| damaged(format!("a row of {} numbers, not {K}", row.len())))?;
        if self.rows.len() != self.rows_written {
            return Err(damaged(format!(
                "{} rows, but the checkpoint wrote {}",
                self.rows.len(),
                self.rows_written
            )));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn appended_rows_read_back_to_the_same_bits_and_the_checkpoint_length() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("log.csv");
        let header = ["t".to_owned(), "x".to_owned()];
        let mut log = CsvLog::<2>::default();
        let rows = [[0.1, 1.0 / 3.0], [2.5e-7, f64::NAN], [1e300, -0.0]];
        log.push(rows[0]);
        log.flush(&path, &header).unwrap();
        log.push(rows[1]);
        log.flush(&path, &header).unwrap();
        let at_checkpoint = log.clone();
        log.push(rows[2]);
        log.flush(&path, &header).unwrap();

        let mut resumed = at_checkpoint.clone();
        resumed.rows.clear();
        resumed.reload(&path).unwrap();
        assert_eq!(resumed.len(), 2);
        for (a, b) in resumed.iter().zip(&rows) {
            assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits));
        }
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text.lines().count(), 3, "{text}");
        assert!(text.starts_with("t,x\n"), "{text}");
    }

    #[test]
    fn a_file_shorter_than_its_checkpoint_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("log.csv");
        let mut log = CsvLog::<1>::default();
        log.push([1.0]);
        log.flush(&path, &["t".to_owned()]).unwrap();
        std::fs::write(&path, "t\n").unwrap();
        let err = log.reload(&path).unwrap_err().0;
        assert!(err.contains("changed since its checkpoint"), "{err}");
    }
}
