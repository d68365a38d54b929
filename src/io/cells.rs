//! Rows of rcv-est's own CSV outputs (`estimates.csv`, `innovations.csv`)
//! read through serde, with one error mapping ([`Rows`]): a cell that does
//! not parse or holds a value that is not allowed is an [`Error::BadCell`]
//! naming the file, line, column and cell; a row the csv crate cannot split
//! is an [`Error::BadRow`].
use std::path::Path;

use serde::de::DeserializeOwned;

use crate::error::{Error, Result};

/// A CSV file being read row by row into serde types.
pub struct Rows<'a> {
    rdr: ::csv::Reader<std::fs::File>,
    headers: ::csv::StringRecord,
    path: &'a Path,
    lines: LineIndex,
}

/// Line numbers of byte offsets met in increasing order, counted by a second
/// forward read of the file: the csv crate's own line count skips blank
/// lines, and an error should name the line an editor shows.
struct LineIndex {
    file: std::io::BufReader<std::fs::File>,
    /// Bytes counted so far.
    offset: u64,
    /// The line `offset` is on (the first is line 1).
    line: u64,
}

impl LineIndex {
    fn open(path: &Path) -> Result<Self> {
        let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
        Ok(LineIndex {
            file: std::io::BufReader::new(file),
            offset: 0,
            line: 1,
        })
    }

    /// The line of the record the csv crate places at byte `offset` (not
    /// before the last one asked for). The crate may place a record on the
    /// line end or the blank lines before it, so line ends right after
    /// `offset` are counted too: no record starts with one.
    fn line_at(&mut self, offset: u64, path: &Path) -> Result<u64> {
        use std::io::BufRead;
        loop {
            let buf = self.file.fill_buf().map_err(|e| Error::io(path, e))?;
            let n = if self.offset < offset {
                buf.len().min((offset - self.offset) as usize)
            } else {
                buf.iter()
                    .take_while(|&&b| b == b'\r' || b == b'\n')
                    .count()
            };
            if n == 0 {
                return Ok(self.line);
            }
            self.line += buf[..n].iter().filter(|&&b| b == b'\n').count() as u64;
            self.offset += n as u64;
            self.file.consume(n);
        }
    }
}

/// One record, for the checks serde does not make (finite numbers, flags).
pub struct Record<'a> {
    rec: &'a ::csv::StringRecord,
    headers: &'a ::csv::StringRecord,
    path: &'a Path,
    /// Line in the file (the header is line 1).
    pub line: u64,
}

impl<'a> Rows<'a> {
    /// Opens `path` ([`crate::io::open_csv`]) and reads its header; every
    /// name of `required` must be in it ([`Error::MissingColumn`]).
    pub fn open(path: &'a Path, required: &[&str]) -> Result<Self> {
        let mut rdr = crate::io::open_csv(path)?;
        let headers = crate::io::csv_header(&mut rdr, path)?;
        if let Some(name) = required.iter().find(|n| !headers.iter().any(|h| h == **n)) {
            return Err(Error::MissingColumn {
                path: path.into(),
                column: name.to_string(),
                found: headers.iter().map(|h| h.to_string()).collect(),
            });
        }
        let lines = LineIndex::open(path)?;
        Ok(Rows {
            rdr,
            headers,
            path,
            lines,
        })
    }

    /// Deserializes every record into `T` (columns by header name) and
    /// passes it with its [`Record`] to `finish`.
    pub fn read<T: DeserializeOwned, U>(
        mut self,
        mut finish: impl FnMut(T, &Record) -> Result<U>,
    ) -> Result<Vec<U>> {
        let mut out = Vec::new();
        let mut rec = ::csv::StringRecord::new();
        loop {
            match self.rdr.read_record(&mut rec) {
                Ok(true) => {}
                Ok(false) => break,
                Err(e) => {
                    let byte = e.position().map_or(u64::MAX, |p| p.byte());
                    return Err(Error::BadRow {
                        path: self.path.into(),
                        line: self.lines.line_at(byte, self.path)?,
                        message: e.to_string(),
                    });
                }
            }
            let byte = rec.position().map_or(u64::MAX, |p| p.byte());
            let line = self.lines.line_at(byte, self.path)?;
            let r = Record {
                rec: &rec,
                headers: &self.headers,
                path: self.path,
                line,
            };
            let row = rec
                .deserialize(Some(&self.headers))
                .map_err(|e| r.error(e))?;
            out.push(finish(row, &r)?);
        }
        Ok(out)
    }
}

impl Record<'_> {
    /// The text of the cell under `column` ("" when there is none).
    pub fn cell(&self, column: &str) -> &str {
        self.headers
            .iter()
            .position(|h| h == column)
            .and_then(|k| self.rec.get(k))
            .unwrap_or("")
    }

    /// [`Error::BadCell`] at `column`: `what` then the cell, quoted.
    pub fn bad_cell(&self, column: &str, what: &str) -> Error {
        Error::BadCell {
            path: self.path.into(),
            line: self.line,
            column: column.to_string(),
            message: format!("{what} {:?}", self.cell(column)),
        }
    }

    /// `v` when finite, else the [`Record::bad_cell`] of `column`.
    pub fn finite(&self, column: &str, v: f64) -> Result<f64> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self.bad_cell(column, "not a finite number:"))
        }
    }

    /// The one mapping of a csv/serde error of this record.
    fn error(&self, e: ::csv::Error) -> Error {
        if let ::csv::ErrorKind::Deserialize { err, .. } = e.kind() {
            if let Some(column) = err.field().and_then(|k| self.headers.get(k as usize)) {
                let what = match err.kind() {
                    ::csv::DeserializeErrorKind::ParseFloat(_) => "not a finite number:".into(),
                    other => format!("{other}:"),
                };
                return self.bad_cell(column, &what);
            }
        }
        Error::BadRow {
            path: self.path.into(),
            line: self.line,
            message: e.to_string(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, serde::Deserialize)]
    struct Row {
        t: f64,
        name: String,
    }

    fn read(text: &str) -> Result<Vec<(f64, String)>> {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("x.csv");
        std::fs::write(&p, text).unwrap();
        Rows::open(&p, &["t", "name"])?.read(|r: Row, rec| Ok((rec.finite("t", r.t)?, r.name)))
    }

    #[test]
    fn columns_by_name_in_any_order() {
        let rows = read("name,extra,t\na,x,0.5\nb,y,1\n").unwrap();
        assert_eq!(rows, [(0.5, "a".to_string()), (1.0, "b".to_string())]);
    }

    #[test]
    fn a_bad_cell_names_line_column_and_cell() {
        for (text, want) in [
            (
                "t,name\n1,a\n1x,b\n",
                ":3: column `t`: not a finite number: \"1x\"",
            ),
            (
                "t,name\n1,a\ninf,b\n",
                ":3: column `t`: not a finite number: \"inf\"",
            ),
        ] {
            let e = read(text).unwrap_err().to_string();
            assert!(e.ends_with(want), "{e}");
        }
        let e = read("t,name\n1\n").unwrap_err().to_string();
        assert!(e.contains("x.csv:2: "), "{e}");
        let e = read("t\n1\n").unwrap_err().to_string();
        assert!(e.contains("name"), "{e}");
    }

    #[test]
    fn blank_lines_and_crlf_keep_the_line_an_editor_shows() {
        // The bad cell is on line 5 of each text, counting the blank lines.
        for text in [
            "t,name\n1,a\n\n2,b\n1x,c\n",
            "t,name\r\n1,a\r\n\r\n2,b\r\n1x,c\r\n",
        ] {
            let e = read(text).unwrap_err().to_string();
            assert!(e.contains("x.csv:5: column `t`"), "{e}");
        }
        let e = read("t,name\n1,a\n\n2\n").unwrap_err().to_string();
        assert!(e.contains("x.csv:4: "), "{e}");
    }
}
