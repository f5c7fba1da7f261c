//! Reading the project's tables (drive cycles, the OCV table, split schedules): bounded, from
//! regular files only, parsed by the `csv` crate (quoting, a UTF-8 BOM, `#` comments), every
//! problem reported with the file and the line.

use std::io::Read as _;
use std::path::Path;

/// The largest table read \[bytes\]: a 1 Hz cycle of a whole day is about 1 MB.
pub const MAX_TABLE_BYTES: u64 = 64 << 20;

/// What a path is, for messages: "a regular file", "a named pipe", "a folder".
pub fn kind_of(t: std::fs::FileType) -> &'static str {
    use std::os::unix::fs::FileTypeExt as _;
    if t.is_file() {
        "a regular file"
    } else if t.is_dir() {
        "a folder"
    } else if t.is_fifo() {
        "a named pipe"
    } else if t.is_char_device() {
        "a character device"
    } else if t.is_block_device() {
        "a block device"
    } else if t.is_socket() {
        "a socket"
    } else if t.is_symlink() {
        "a symbolic link"
    } else {
        "not a file of a known kind"
    }
}

/// A file that could not be read: what failed, naming the file, and the OS error where an OS
/// call failed (taken there, so that a caller can tell a machine's failure, too few
/// descriptors or no memory, from a missing or refused file without reading the words).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FileError {
    pub message: String,
    /// The OS error (errno) of the call that failed; None for a refusal (a FIFO, too big).
    pub errno: Option<i32>,
}

impl FileError {
    /// `message`, of the OS error `e`.
    pub fn io(message: String, e: &std::io::Error) -> FileError {
        FileError { message, errno: e.raw_os_error() }
    }

    /// A refusal, no OS error.
    pub fn refused(message: String) -> FileError {
        FileError { message, errno: None }
    }

    /// The same failure, its message made by `f` from the message.
    pub fn map(self, f: impl FnOnce(String) -> String) -> FileError {
        FileError { message: f(self.message), errno: self.errno }
    }
}

impl std::fmt::Display for FileError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl From<FileError> for String {
    fn from(e: FileError) -> Self {
        e.message
    }
}

/// Opens `path` for reading if it is a regular file, with its size. A FIFO, a device or a folder
/// is refused before it is opened (opening a FIFO waits for a writer, opening a device may act
/// on it), and again on the open descriptor: the open does not block (`O_NONBLOCK`, which
/// changes nothing for a regular file's reads), so a FIFO put there in between is refused too.
/// The error reads "not a regular file (a named pipe)".
pub fn open_regular(path: &Path) -> Result<(std::fs::File, u64), FileError> {
    use std::os::unix::fs::OpenOptionsExt as _;
    let refuse = |t: std::fs::FileType| FileError::refused(format!("not a regular file ({})", kind_of(t)));
    let os = |e: std::io::Error| FileError::io(e.to_string(), &e);
    let meta = std::fs::metadata(path).map_err(os)?;
    if !meta.is_file() {
        return Err(refuse(meta.file_type()));
    }
    let file = std::fs::OpenOptions::new().read(true).custom_flags(libc::O_NONBLOCK).open(path).map_err(os)?;
    let meta = file.metadata().map_err(os)?;
    if !meta.is_file() {
        return Err(refuse(meta.file_type()));
    }
    Ok((file, meta.len()))
}

/// Reads `path` as UTF-8 text: a regular file ([`open_regular`]: a FIFO, a device or a folder is
/// refused before it is opened, so nothing blocks) of at most [`MAX_TABLE_BYTES`]. `what` names
/// it in errors ("the drive cycle"). [`read_text`] with the error as text.
pub fn read_text_file(path: &Path, what: &str) -> Result<String, String> {
    read_text(path, what).map_err(String::from)
}

/// [`read_text_file`], its error with the OS error where an OS call failed.
pub fn read_text(path: &Path, what: &str) -> Result<String, FileError> {
    let shown = path.display();
    let cannot = |e: FileError| e.map(|m| format!("cannot read {what} {shown}: {m}"));
    let (file, len) = open_regular(path).map_err(cannot)?;
    if len > MAX_TABLE_BYTES {
        return Err(FileError::refused(format!("cannot read {what} {shown}: {len} bytes, more than the limit of {MAX_TABLE_BYTES}")));
    }
    let mut bytes = Vec::new();
    file.take(MAX_TABLE_BYTES + 1).read_to_end(&mut bytes).map_err(|e| cannot(FileError::io(e.to_string(), &e)))?;
    if bytes.len() as u64 > MAX_TABLE_BYTES {
        return Err(FileError::refused(format!("cannot read {what} {shown}: more than the limit of {MAX_TABLE_BYTES} bytes")));
    }
    text_of(bytes, &shown.to_string()).map_err(FileError::refused)
}

/// `bytes` as UTF-8 text, or an error naming the line of the first byte that is not.
pub fn text_of(bytes: Vec<u8>, origin: &str) -> Result<String, String> {
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let line = 1 + e.as_bytes()[..at].iter().filter(|&&b| b == b'\n').count();
        format!("{origin}, line {line}: not UTF-8 text (byte {at}); save the file as UTF-8")
    })
}

/// One data row: its line in the file (1-based) and its cells, trimmed.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub line: u64,
    pub cells: Vec<String>,
}

/// Reads CSV `text` whose header is exactly `header` (a UTF-8 BOM and `#` comment lines are
/// skipped, cells trimmed, quoted cells allowed). Every row must have as many fields as the
/// header. `at(line)` formats a location for the errors ("file, line 3").
pub fn read_rows(text: &str, header: &[&str], at: &dyn Fn(u64) -> String) -> Result<Vec<Row>, String> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    // Comment lines blanked rather than skipped by the reader, whose line count omits them.
    let text: String = text
        .split_inclusive('\n')
        .map(|l| if l.trim_start().starts_with('#') { if l.ends_with('\n') { "\n" } else { "" } } else { l })
        .collect();
    let mut reader = csv::ReaderBuilder::new().has_headers(false).flexible(true).trim(csv::Trim::All).from_reader(text.as_bytes());
    // The line of a record from its byte offset (the reader's own line count skips blank lines).
    let newlines: Vec<usize> = text.bytes().enumerate().filter(|(_, b)| *b == b'\n').map(|(i, _)| i).collect();
    // (a record's offset may point at the blank lines before it: they are skipped)
    let bytes = text.as_bytes();
    let line_of = |p: Option<&csv::Position>| {
        p.map_or(0, |p| {
            let mut b = p.byte() as usize;
            while bytes.get(b).is_some_and(|c| *c == b'\n' || *c == b'\r') {
                b += 1;
            }
            1 + newlines.partition_point(|&i| i < b) as u64
        })
    };
    let csv_error = |e: csv::Error| format!("{}: {e}", at(line_of(e.position())));
    let mut records = reader.records();
    let first = records.next().ok_or_else(|| format!("{}: the file is empty, expected the header {}", at(1), header.join(",")))?;
    let first = first.map_err(csv_error)?;
    let line0 = line_of(first.position());
    // (what was found is not shown: the file may be anything, its bytes are not for a message)
    if let Some(j) = (0..header.len().max(first.len())).find(|&j| first.get(j) != header.get(j).copied()) {
        return Err(format!("{}, column {}: expected the header {}", at(line0), j + 1, header.join(",")));
    }
    let mut rows = Vec::new();
    for r in records {
        let r = r.map_err(csv_error)?;
        let line = line_of(r.position());
        if r.len() != header.len() {
            let hint = if r.len() > header.len() { "; a decimal comma? numbers take a decimal point" } else { "" };
            return Err(format!("{}: {} fields, expected {} ({}){hint}", at(line), r.len(), header.len(), header.join(",")));
        }
        rows.push(Row { line, cells: r.iter().map(str::to_owned).collect() });
    }
    Ok(rows)
}

/// The cell `j` of `row` as a finite number; `name` is the column's in errors, which give the
/// line and column but not a cell that is not a number (it may be anything).
pub fn number(row: &Row, j: usize, name: &str, at: &dyn Fn(u64) -> String) -> Result<f64, String> {
    let s = row.cells.get(j).map_or("", String::as_str);
    let x: f64 = s.parse().map_err(|_| format!("{}, column {}: {name} is not a number", at(row.line), j + 1))?;
    if x.is_finite() { Ok(x) } else { Err(format!("{}, column {}: {name} {x} is not finite", at(row.line), j + 1)) }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(l: u64) -> String {
        format!("t.csv, line {l}")
    }

    /// A table of exactly MAX_TABLE_BYTES is read; one byte more is refused before it is read
    /// (sparse files of NUL bytes, valid UTF-8: no disk space used).
    #[test]
    fn the_size_limit_is_inclusive() {
        let dir = std::env::temp_dir().join(format!("hev-csvfile-limit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("big.csv");
        let file = std::fs::File::create(&path).unwrap();
        file.set_len(MAX_TABLE_BYTES).unwrap();
        let at_limit = read_text_file(&path, "the table").map(|t| t.len() as u64);
        file.set_len(MAX_TABLE_BYTES + 1).unwrap();
        let above = read_text_file(&path, "the table");
        std::fs::remove_dir_all(&dir).unwrap();
        assert_eq!(at_limit, Ok(MAX_TABLE_BYTES));
        let e = above.unwrap_err();
        assert!(e.ends_with(&format!("{} bytes, more than the limit of {MAX_TABLE_BYTES}", MAX_TABLE_BYTES + 1)), "{e}");
    }

    #[test]
    fn bom_comments_quotes_and_field_counts() {
        let rows = read_rows("\u{feff}a,b\n# note\n\"1\", 2\n\n3,4\n", &["a", "b"], &at).unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!((rows[0].line, rows[0].cells.clone()), (3, vec!["1".to_owned(), "2".to_owned()]));
        assert_eq!(rows[1].line, 5);
        let e = read_rows("a,b\n0,0\n1,5,3\n", &["a", "b"], &at).unwrap_err();
        assert_eq!(e, "t.csv, line 3: 3 fields, expected 2 (a,b); a decimal comma? numbers take a decimal point");
        let e = read_rows("a,b\n1\n", &["a", "b"], &at).unwrap_err();
        assert_eq!(e, "t.csv, line 2: 1 fields, expected 2 (a,b)");
        let e = read_rows("a;b\n1;2\n", &["a", "b"], &at).unwrap_err();
        assert_eq!(e, "t.csv, line 1, column 1: expected the header a,b");
        let e = read_rows("a,c,secret\n1,2\n", &["a", "b"], &at).unwrap_err();
        assert_eq!(e, "t.csv, line 1, column 2: expected the header a,b");
        let e = read_rows("a,b,secret\n1,2\n", &["a", "b"], &at).unwrap_err();
        assert_eq!(e, "t.csv, line 1, column 3: expected the header a,b");
        let e = read_rows("a\n1\n", &["a", "b"], &at).unwrap_err();
        assert_eq!(e, "t.csv, line 1, column 2: expected the header a,b");
    }

    /// A FIFO is refused without blocking (no writer ever opens it: an open() would wait).
    #[test]
    fn a_fifo_is_refused_before_it_is_opened() {
        let dir = std::env::temp_dir().join(format!("hev-csvfile-fifo-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let fifo = dir.join("c.csv");
        let c = std::ffi::CString::new(fifo.as_os_str().as_encoded_bytes()).unwrap();
        // SAFETY: a valid C string.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        let e = read_text_file(&fifo, "the drive cycle");
        std::fs::remove_dir_all(&dir).unwrap();
        assert_eq!(e.unwrap_err(), format!("cannot read the drive cycle {}: not a regular file (a named pipe)", fifo.display()));
    }

    /// A cell that is not a number is located, not shown (the file may be anything).
    #[test]
    fn a_cell_that_is_not_a_number_is_located_not_shown() {
        let rows = read_rows("a,b\n1,root:x:0:0\n", &["a", "b"], &at).unwrap();
        assert_eq!(number(&rows[0], 0, "a", &at), Ok(1.0));
        assert_eq!(number(&rows[0], 1, "b", &at).unwrap_err(), "t.csv, line 2, column 2: b is not a number");
    }

    #[test]
    fn only_bounded_regular_files_are_read() {
        let e = read_text_file(Path::new("/dev/zero"), "the table").unwrap_err();
        assert_eq!(e, "cannot read the table /dev/zero: not a regular file (a character device)");
        let e = read_text_file(Path::new("/"), "the table").unwrap_err();
        assert_eq!(e, "cannot read the table /: not a regular file (a folder)");
        let e = text_of(b"a,b\n1,2\n3,\xff\n".to_vec(), "t.csv").unwrap_err();
        assert_eq!(e, "t.csv, line 3: not UTF-8 text (byte 10); save the file as UTF-8");
    }
}
