//! Reading the `sweep.csv` a sweep resumes from, strictly: hev rewrites the whole file from
//! what it read, so anything it could not read back whole would be lost without a word. The
//! file is either read completely — every row of a run of this spec, in this spec's columns,
//! each cell what hev writes there — or refused before any work with its line, its column and
//! what was expected there (never the bytes found: the file may not be what it claims to be).
//! The one thing handled rather than refused is a last line an interrupted write cut short (no
//! line end, and not a whole row): it is left out and its run runs again, and the notes say so.

use super::Plan;
use super::run::{Cell, Row, SUMMARY_COLUMNS, header};
use super::stored::Stored;
use std::collections::HashMap;
use std::path::Path;

/// The statuses of a row, as `run::run_case` writes them.
const STATUSES: [&str; 3] = ["ok", "stranded", "error"];

/// What a sweep resumes from.
#[derive(Debug, Default)]
pub struct Resume {
    /// The rows of this spec's runs, by run_id, in this spec's columns.
    pub rows: HashMap<String, Stored>,
    /// What the user should know (a last line cut off, rows dropped when asked to).
    pub notes: Vec<String>,
}

/// Reads `path` (an existing sweep.csv, or none) for the runs `plan` of the spec at
/// `spec_path`, whose parameter columns are `keys`. Rows of runs that are not planned (another
/// spec's, this spec's before a change, runs on other FMUs) are refused unless `drop_other`.
pub fn read(path: &Path, keys: &[String], plan: &Plan, spec_path: &Path, drop_other: bool) -> Result<Resume, String> {
    let shown = path.display().to_string();
    let (file, max) = match open_bounded(path, plan.len()) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Resume::default()),
        Err(e) => return Err(format!("{shown}: {e}")),
    };
    let expected = header(keys);
    let mut resume = Resume::default();
    // the byte where a last line without its line end begins (none: the file ends with one)
    let open_from = last_line_open_at(&file).map_err(|e| format!("{shown}: {e}"))?;
    // (read as a stream, not whole: 300 MB for 1e6 rows, besides the rows kept)
    let at = |pos: u64, limit: u64| std::io::BufReader::new(std::io::Read::take(At { file: &file, pos }, limit));
    let cut = |line: u64, why: &str| format!("{shown}:{line}: the last line is cut short ({why}, and no line end: an interrupted write); it is left out and its run runs again");
    let mut reader = csv::ReaderBuilder::new().has_headers(false).flexible(true).from_reader(at(0, max + 1));
    let mut records = reader.records();
    let Some(first) = records.next() else { return Ok(resume) };
    let head = first.map_err(|e| at_error(&shown, &e))?;
    if let Some(e) = nul_error(&shown, &file, &head) {
        return Err(e);
    }
    let head: Vec<String> = head.iter().map(str::to_owned).collect();
    if head.first().map(String::as_str) == Some("\u{feff}run_id") {
        return Err(format!("{shown}:1: the file begins with a byte-order mark: hev writes sweep.csv without one; remove it, or give another --out"));
    }
    let open_header = head != expected && head.len() <= expected.len() && expected.join(",").starts_with(&head.join(",")) && open_from == 0;
    if open_header {
        resume.notes.push(cut(1, "a part of the header"));
        return Ok(resume);
    }
    let other_spec = head != expected && check_header(&shown, &head, &expected)?;
    // each run's cases (a run may be several cases: values equal to the defaults)
    let by_id: HashMap<&str, Vec<usize>> = (0..plan.len()).fold(HashMap::new(), |mut m, i| {
        m.entry(plan.run_id(i)).or_default().push(i);
        m
    });
    let stored_head: std::sync::Arc<[String]> = expected.clone().into();
    // each run_id's first line and the byte where it begins (a row read again from there when
    // the run_id comes again: the rows are kept in this spec's columns only)
    let mut first_line: HashMap<String, (u64, usize)> = HashMap::new();
    // the lines of rows of runs that are not planned; the rows of planned runs under another
    // spec's header with a cell in a column this spec has not (kept with --drop-other-rows,
    // without that cell: their figures are this spec's runs')
    let mut other: Vec<u64> = Vec::new();
    let mut other_ids = std::collections::HashSet::new();
    let mut foreign = (0, 0);
    for rec in records {
        let rec = rec.map_err(|e| at_error(&shown, &e))?;
        if let Some(e) = nul_error(&shown, &file, &rec) {
            return Err(e);
        }
        if rec.position().is_some_and(|p| p.byte() > max) {
            return Err(format!("{shown}: {}", too_big(max, plan.len())));
        }
        let (line, byte) = rec.position().map_or((0, 0), |p| record_start(&file, p));
        let open = byte >= open_from;
        if rec.len() != head.len() {
            if open {
                resume.notes.push(cut(line, &format!("{} of its {} cells", rec.len(), head.len())));
                continue;
            }
            return Err(format!("{shown}:{line}: {} cells, the header has {}: hev writes every row whole; mend or delete the row (a deleted row runs again)", rec.len(), head.len()));
        }
        let row: Row = head.iter().cloned().zip(rec.iter().map(str::to_owned)).collect();
        if let Err(e) = check_row(&head, &row) {
            if open {
                resume.notes.push(cut(line, "not a whole row"));
                continue;
            }
            return Err(format!("{shown}:{line}: {e}; mend or delete the row (a deleted row runs again)"));
        }
        let id = row.get("run_id").cloned().unwrap_or_default();
        if let Some(&(l, first_at)) = first_line.get(&id) {
            // hev writes one run's row once for each case of it: the same cells
            let first = csv::ReaderBuilder::new().has_headers(false).flexible(true).from_reader(at(first_at as u64, max)).records().next().and_then(Result::ok);
            let c = first.map_or(Some(0), |f| f.iter().zip(rec.iter()).position(|(a, b)| a != b));
            let Some(c) = c.filter(|_| !other_ids.contains(&id)) else { continue };
            return Err(format!(
                "{shown}:{line}: the run_id of line {l} again, with another {} (column {}): keep one of the two rows, or delete both to run it again",
                head[c],
                c + 1
            ));
        }
        first_line.insert(id.clone(), (line, byte));
        let Some(cases) = by_id.get(id.as_str()) else {
            other.push(line);
            other_ids.insert(id);
            continue;
        };
        // under another spec's header: a cell in a column this spec has not would be lost
        if other_spec && head.iter().zip(rec.iter()).any(|(h, c)| !c.is_empty() && !expected.contains(h)) {
            foreign = (foreign.0 + 1, if foreign.0 == 0 { line } else { foreign.1 });
        }
        // the row's key cells are its case's (hev writes the first case's for each)
        let fits = |i: &&usize| plan.cells(**i).all(|(k, v)| row.get(k).is_none_or(|c| c == v));
        let Some(&case) = cases.iter().find(fits) else {
            let (k, v) = plan.cells(cases[0]).find(|(k, v)| row.get(*k).is_some_and(|c| c != v)).unwrap_or_default();
            let c = head.iter().position(|h| *h == k).map_or(0, |c| c + 1);
            return Err(format!("{shown}:{line}: column {c} ({k}) is not the value of its run's case, {v}: the row's figures would be taken for another case; mend or delete the row (a deleted row runs again)"));
        };
        let mut row = row;
        for (k, v) in plan.cells(case) {
            row.insert(k.to_owned(), v.to_owned());
        }
        resume.rows.insert(id, Stored::new(&stored_head, &row));
    }
    if !other.is_empty() || foreign.0 > 0 {
        let spec = spec_path.display();
        let rows = |n: usize, what: &str| if n == 1 { format!("1 row {what}") } else { format!("{n} rows {what}") };
        let mut parts = Vec::new();
        if let Some(l) = other.first() {
            let runs = if other.len() == 1 { "of a run that is" } else { "of runs that are" };
            parts.push(format!("{} not a case of {spec} (the first at line {l}: another spec's, this spec's before a change, or runs on other FMUs)", rows(other.len(), runs)));
        }
        if foreign.0 > 0 {
            parts.push(format!("{} with cells in columns {spec} has not (the first at line {})", rows(foreign.0, "of its runs"), foreign.1));
        }
        let columns = if other_spec { " under another spec's columns" } else { "" };
        if !drop_other {
            return Err(format!(
                "{shown} holds {}{columns}. Writing this sweep there would drop them: give another --out, or --drop-other-rows to drop them",
                parts.join(", and ")
            ));
        }
        resume.notes.push(format!("{shown}: dropped {} (--drop-other-rows)", parts.join(", and the cells of ")));
    }
    Ok(resume)
}

/// The most bytes a sweep.csv of `cases` cases is read to: hev writes some 600 bytes a row
/// (a long error message some more), so this much a case and a margin for hand-edited ones.
const MAX_BYTES_A_CASE: u64 = 16 << 10;

/// Opens sweep.csv at `path`, a regular file (a FIFO or a device there, a link planted to
/// /dev/zero, would block or never end: refused before it is opened) of at most
/// [`MAX_BYTES_A_CASE`] a case of the sweep and 64 MB; gives it and that bound.
fn open_bounded(path: &Path, cases: usize) -> std::io::Result<(std::fs::File, u64)> {
    let max = hev_physics::csvfile::MAX_TABLE_BYTES.saturating_add(MAX_BYTES_A_CASE.saturating_mul(cases as u64));
    let (file, len) = hev_physics::csvfile::open_regular(path).map_err(|e| match std::fs::metadata(path) {
        Err(m) if m.kind() == std::io::ErrorKind::NotFound => m,
        _ => std::io::Error::other(format!("{e}: hev keeps sweep.csv as a regular file of its own; move it away")),
    })?;
    if len > max {
        return Err(std::io::Error::other(too_big(max, cases)));
    }
    Ok((file, max))
}

fn too_big(max: u64, cases: usize) -> String {
    format!("more bytes than a sweep.csv of {cases} cases can hold ({max} bytes): not a sweep.csv hev wrote; move it away")
}

/// Reads `file` from `pos` on (`pread`: readers at several places of one file).
struct At<'a> {
    file: &'a std::fs::File,
    pos: u64,
}

impl std::io::Read for At<'_> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = std::os::unix::fs::FileExt::read_at(self.file, buf, self.pos)?;
        self.pos += n as u64;
        Ok(n)
    }
}

/// The line and byte where the record at `p` begins. After a CRLF line end (a file saved by an
/// editor on Windows) csv gives the position of the LF, the record before having ended at the
/// CR: a byte and a line before the record itself (its errors would name the line before, and
/// a cut last line would not be seen as the open one).
pub(crate) fn record_start(file: &std::fs::File, p: &csv::Position) -> (u64, usize) {
    let (line, byte) = (p.line(), usize::try_from(p.byte()).unwrap_or(usize::MAX));
    let mut b = [0u8; 1];
    match std::os::unix::fs::FileExt::read_exact_at(file, &mut b, p.byte()) {
        Ok(()) if b[0] == b'\n' => (line + 1, byte.saturating_add(1)),
        _ => (line, byte),
    }
}

/// The byte where the file's last line begins if it has no line end (an interrupted write),
/// else `usize::MAX`: found from the end, a block at a time.
fn last_line_open_at(file: &std::fs::File) -> std::io::Result<usize> {
    use std::os::unix::fs::FileExt as _;
    let len = file.metadata()?.len();
    let mut end = len;
    let mut block = vec![0u8; 64 << 10];
    while end > 0 {
        let start = end.saturating_sub(block.len() as u64);
        let part = block.get_mut(..(end - start) as usize).unwrap_or_default();
        file.read_exact_at(part, start)?;
        if end == len && part.last() == Some(&b'\n') {
            return Ok(usize::MAX);
        }
        if let Some(i) = part.iter().rposition(|b| *b == b'\n') {
            return Ok(usize::try_from(start).unwrap_or(usize::MAX).saturating_add(i + 1));
        }
        end = start;
    }
    Ok(if len == 0 { usize::MAX } else { 0 })
}

/// A header other than `expected`: Ok(true) when it is a sweep.csv of another spec (the
/// settings and the summary's columns around other parameter columns); else the error that
/// names the first column that is not what this spec's sweep.csv has.
fn check_header(shown: &str, head: &[String], expected: &[String]) -> Result<bool, String> {
    let ours = "restore it, or give another --out (hev rewrites the file in its own columns and would drop what it cannot place)";
    if head.len() == 1 && head[0].contains(';') {
        return Err(format!("{shown}:1: the cells are separated by ';': a sweep.csv is comma-separated (RFC 4180); {ours}"));
    }
    let fixed = 1 + super::spec::SETTINGS.len();
    let params = |h: &[String]| h.get(fixed..h.len().saturating_sub(SUMMARY_COLUMNS.len())).map(<[String]>::to_vec).unwrap_or_default();
    let frame = head.len() >= expected.len() - params(expected).len()
        && head[..fixed] == expected[..fixed]
        && head[head.len() - SUMMARY_COLUMNS.len()..].iter().zip(SUMMARY_COLUMNS).all(|(a, (b, _))| a == b)
        && params(head).iter().all(|k| k.contains('.') && !k.starts_with('.') && !k.ends_with('.'));
    if frame {
        return Ok(true);
    }
    let c = head.iter().zip(expected).position(|(a, b)| a != b).unwrap_or(head.len().min(expected.len()));
    Err(match expected.get(c) {
        Some(want) => format!("{shown}:1: column {} of the header is not `{want}`, which this spec's sweep.csv has there; {ours}", c + 1),
        None => format!("{shown}:1: column {} of the header is not one of this spec's sweep.csv, which has {} columns; {ours}", c + 1, expected.len()),
    })
}

/// A row is what hev writes: a run's key, a known status, numbers where the figures are.
fn check_row(head: &[String], row: &Row) -> Result<(), String> {
    let col = |name: &str| head.iter().position(|h| h == name).map_or(0, |i| i + 1);
    let cell = |name: &str| row.get(name).map_or("", String::as_str);
    let id = cell("run_id");
    if id.len() != 16 || !id.bytes().all(|b| b.is_ascii_hexdigit() && !b.is_ascii_uppercase()) {
        return Err(format!("column {} (run_id) is not a run's key (16 hexadecimal digits)", col("run_id")));
    }
    let status = cell("status");
    if !STATUSES.contains(&status) {
        return Err(format!("column {} (status) is not ok, stranded or error", col("status")));
    }
    let ended = status != "error";
    let number = |name: &str, required: bool| -> Result<(), String> {
        let c = cell(name);
        match (c.is_empty(), c.parse::<f64>()) {
            (true, _) if !required => Ok(()),
            (true, _) => Err(format!("column {} ({name}) is empty in a row marked {status}, where hev writes a number", col(name))),
            (false, Ok(_)) => Ok(()),
            (false, Err(_)) => Err(format!("column {} ({name}) is not a number", col(name))),
        }
    };
    let flag = |name: &str, required: bool| -> Result<(), String> {
        let c = cell(name);
        if ["true", "false"].contains(&c) || (c.is_empty() && !required) {
            Ok(())
        } else {
            Err(format!("column {} ({name}) is not true or false", col(name)))
        }
    };
    for (name, kind) in SUMMARY_COLUMNS {
        match kind {
            Cell::Number => number(name, ended)?,
            Cell::OptionalNumber => number(name, false)?,
            Cell::WallTime => number(name, true)?,
            Cell::Flag => flag(name, ended)?,
            Cell::OptionalFlag => flag(name, false)?,
            Cell::Text | Cell::Status => {}
        }
    }
    Ok(())
}

/// The error of a record that holds a NUL byte, at the line and column of its first: hev
/// writes none, and a file system can leave the end of a file that was being written as zeros
/// when the machine stops (not a line cut short, whose run would run again unsaid).
fn nul_error(shown: &str, file: &std::fs::File, rec: &csv::StringRecord) -> Option<String> {
    use std::io::Read as _;
    if !rec.iter().any(|c| c.contains('\0')) {
        return None;
    }
    let (mut line, start) = rec.position().map_or((1, 0), |p| (p.line(), p.byte()));
    let mut column = 1;
    for b in std::io::BufReader::new(At { file, pos: start }).bytes() {
        match b {
            Ok(0) | Err(_) => break,
            Ok(b'\n') => (line, column) = (line + 1, 1),
            // (a character's first byte: the column counts characters)
            Ok(b) if b & 0xC0 != 0x80 => column += 1,
            Ok(_) => {}
        }
    }
    Some(format!("{shown}:{line}:{column}: a NUL byte, which hev never writes (the end of a file being written when the machine stopped can be left as zeros); delete the line from there (its run runs again), or give another --out"))
}

/// A CSV error with its line (the csv crate's: a cell that is not UTF-8 text).
fn at_error(shown: &str, e: &csv::Error) -> String {
    let line = e.position().map_or(0, csv::Position::line);
    let what = match e.kind() {
        csv::ErrorKind::Utf8 { .. } => "not UTF-8 text".to_owned(),
        _ => "not CSV that hev wrote".to_owned(),
    };
    format!("{shown}:{line}: {what}; mend or delete the line, or give another --out")
}
