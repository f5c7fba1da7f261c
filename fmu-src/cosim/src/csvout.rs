//! results.csv as the master writes it, through the `csv` crate (RFC 4180): a column name or a
//! String value with a comma, a quote or a line break is quoted (quotes doubled) and reads back
//! as it was, by pandas or any CSV reader; numbers in the shortest form that reads back as the
//! same double.
//!
//! The recorder is called at every output interval: a row of numbers is formatted into one
//! reused line and written as it is (a number never needs quotes: its text is digits, `.`,
//! `-`, `e`, `NaN` or `inf`, none of the bytes the `csv` crate quotes for), so that nothing is
//! allocated or scanned per value; the header and a row with a String value go through the
//! `csv` crate's quoting.

use crate::master::Recorder;
use std::fmt::Write as _;
use std::io::Write as _;

/// Writes `v` into `out` (cleared first) as results.csv has it: the shortest text that reads back
/// as the same f64 (Rust's `Display`), with an exponent below 1e-5 and from 1e16 on in magnitude
/// (`1e-308`, not 326 digits); `NaN`, `inf`, `-inf` as pandas and numpy read them.
pub fn write_number(out: &mut String, v: f64) {
    out.clear();
    if v == 0.0 {
        // (about 40 % of a car's recorded values: a machine at rest, a flow that stopped)
        out.push_str(if v.is_sign_negative() { "-0" } else { "0" });
        return;
    }
    if !v.is_finite() || !ryu_writes_as_std(v) {
        // (writing into a String cannot fail)
        let _ = if v == 0.0 || !v.is_finite() || (1e-5..1e16).contains(&v.abs()) { write!(out, "{v}") } else { write!(out, "{v:e}") };
        return;
    }
    // Ryu's digits are the shortest that read back as v and the closest to v among them
    // (Adams, "Ryu: fast float-to-string conversion", PLDI 2018), as std's are, at a fraction of
    // core::fmt's instructions (formatting is the CSV's largest cost); it writes without an
    // exponent over the same range, 1e-5 <= |v| < 1e16, an integer there as "12.0" where
    // `Display` writes "12".
    let mut digits = ryu::Buffer::new();
    let text = digits.format_finite(v);
    out.push_str(text.strip_suffix(".0").unwrap_or(text));
}

/// Whether Ryu gives v's digits as std does. They differ only where two shortest texts are
/// equally close to v (Ryu rounds the tie to even, std up: 0.87213897705078125 is
/// "0.8721389770507812" and "0.8721389770507813"): then v is exactly the midpoint of two texts
/// of at most 17 digits, so its own exact decimal has at most 18. v = m 2^e with m odd and e < 0
/// is m 5^-e / 10^-e, exactly m 5^-e's digits; an integer below 2^53 is its own shortest text
/// (its neighbours lie 1 or less away); from 2^53 on std writes (no such values are recorded).
fn ryu_writes_as_std(v: f64) -> bool {
    const TWO_53: f64 = 9_007_199_254_740_992.0;
    let bits = v.abs().to_bits();
    if f64::from_bits(bits) >= TWO_53 {
        return false;
    }
    let (biased, fraction) = ((bits >> 52) as i32, bits & ((1 << 52) - 1));
    let (m, e) = if biased == 0 { (fraction, -1074) } else { (fraction | 1 << 52, biased - 1075) };
    let zeros = m.trailing_zeros();
    let (m, e) = (m >> zeros, e + zeros as i32);
    // (5^26 > 10^18: from there on m 5^-e has more than 18 digits for any m)
    e >= 0 || e <= -26 || u128::from(m) * 5u128.pow(e.unsigned_abs()) >= 10u128.pow(18)
}
/// A number as results.csv writes it ([`write_number`]), as a new String.
pub fn csv_number(v: f64) -> String {
    let mut s = String::new();
    write_number(&mut s, v);
    s
}

fn io(e: csv::Error) -> std::io::Error {
    match e.into_kind() {
        csv::ErrorKind::Io(e) => e,
        other => std::io::Error::other(format!("{other:?}")),
    }
}

/// CSV results (`time,<comp.var>...`), readable by pandas and fmpy's tools.
pub struct CsvRecorder<W: std::io::Write> {
    /// results.csv, buffered as the `csv` crate's writer buffers (8 KiB).
    out: std::io::BufWriter<W>,
    /// The `csv` writer that quotes the header and the rows with a String value into its
    /// `Vec`, taken back to copy them to `out`.
    quoted: csv::Writer<Vec<u8>>,
    /// The columns of the first record (the header): a row of another length is an error.
    columns: Option<usize>,
    /// A row of numbers as it is written (reused).
    line: Vec<u8>,
    /// The text of the number being written (reused: no allocation per value).
    number: String,
}

/// The `csv` writer of results.csv's quoted records, writing into `buf`: quotes only where a
/// field needs them, one "\n" per row (the csv crate's default is "\r\n").
fn quoting(buf: Vec<u8>) -> csv::Writer<Vec<u8>> {
    csv::WriterBuilder::new()
        .terminator(csv::Terminator::Any(b'\n'))
        .quote_style(csv::QuoteStyle::Necessary)
        .buffer_capacity(1024)
        .from_writer(buf)
}

impl<W: std::io::Write> CsvRecorder<W> {
    /// A recorder writing to `w`.
    pub fn new(w: W) -> Self {
        let out = std::io::BufWriter::with_capacity(8 * 1024, w);
        CsvRecorder { out, quoted: quoting(Vec::new()), columns: None, line: Vec::with_capacity(1024), number: String::with_capacity(32) }
    }

    fn field_number(&mut self, v: f64) -> std::io::Result<()> {
        write_number(&mut self.number, v);
        self.quoted.write_field(&self.number).map_err(io)
    }

    /// A record of `n` fields: of the first record's length (the first sets it).
    fn check_columns(&mut self, n: usize) -> std::io::Result<()> {
        match *self.columns.get_or_insert(n) {
            c if c == n => Ok(()),
            c => Err(std::io::Error::other(format!("a row of {n} fields, where the header has {c}"))),
        }
    }

    /// Ends the record written through the `csv` writer and copies it to `out`.
    fn write_quoted(&mut self) -> std::io::Result<()> {
        self.quoted.write_record(None::<&[u8]>).map_err(io)?;
        let writer = std::mem::replace(&mut self.quoted, quoting(Vec::new()));
        let mut bytes = writer.into_inner().map_err(|e| e.into_error())?;
        let written = self.out.write_all(&bytes);
        bytes.clear();
        self.quoted = quoting(bytes);
        written
    }
}

impl<W: std::io::Write> Recorder for CsvRecorder<W> {
    fn header(&mut self, names: &[String]) -> std::io::Result<()> {
        self.check_columns(names.len() + 1)?;
        let quoted = &mut self.quoted;
        quoted.write_field("time").map_err(io)?;
        for n in names {
            quoted.write_field(n).map_err(io)?;
        }
        self.write_quoted()
    }
    fn row(&mut self, time: f64, values: &[f64]) -> std::io::Result<()> {
        self.check_columns(values.len() + 1)?;
        self.line.clear();
        write_number(&mut self.number, time);
        self.line.extend_from_slice(self.number.as_bytes());
        for &v in values {
            write_number(&mut self.number, v);
            self.line.push(b',');
            self.line.extend_from_slice(self.number.as_bytes());
        }
        self.line.push(b'\n');
        self.out.write_all(&self.line)
    }
    fn row_text(&mut self, time: f64, values: &[f64], texts: &[Option<String>]) -> std::io::Result<()> {
        self.check_columns(values.len() + 1)?;
        self.field_number(time)?;
        for (i, v) in values.iter().enumerate() {
            match texts.get(i) {
                Some(Some(t)) => self.quoted.write_field(t).map_err(io)?,
                _ => self.field_number(*v)?,
            }
        }
        self.write_quoted()
    }
    fn finish(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A row: its time, its values and, where a value is a String, its text.
    type Row<'a> = (f64, Vec<f64>, Vec<Option<&'a str>>);

    fn written(names: &[&str], rows: &[Row]) -> String {
        let mut buf = Vec::new();
        {
            let mut r = CsvRecorder::new(&mut buf);
            r.header(&names.iter().map(|s| s.to_string()).collect::<Vec<_>>()).unwrap();
            for (t, v, texts) in rows {
                let texts: Vec<Option<String>> = texts.iter().map(|t| t.map(str::to_owned)).collect();
                if texts.iter().any(Option::is_some) { r.row_text(*t, v, &texts).unwrap() } else { r.row(*t, v).unwrap() }
            }
            r.finish().unwrap();
        }
        String::from_utf8(buf).unwrap()
    }

    /// RFC 4180: a field with a comma, a quote or a line break is quoted, its quotes doubled;
    /// any other field as it is.
    #[test]
    fn names_and_texts_that_need_quotes_are_quoted() {
        let names = ["bat,1.SOC", "say \"hi\".x", "two\nlines.y", "plain.z"];
        let csv = written(&names, &[(0.5, vec![1.0, f64::NAN, -2.5e-7, 3.0], vec![None, Some("a,\"b\""), None, None])]);
        assert_eq!(csv, "time,\"bat,1.SOC\",\"say \"\"hi\"\".x\",\"two\nlines.y\",plain.z\n0.5,1,\"a,\"\"b\"\"\",-2.5e-7,3\n");
    }

    /// Read back by an independent RFC 4180 reader (the csv crate's reader, which shares no code
    /// path with the writer's quoting decisions): every name and value as written.
    #[test]
    fn what_is_written_reads_back_the_same() {
        let names = ["a,b.c", "\"q\".v", "cr\r.w", "tab\t.u"];
        let values = [f64::MIN_POSITIVE, -0.0, 1e300, std::f64::consts::PI];
        let csv = written(&names, &[(0.0, values.to_vec(), vec![]), (0.1, values.to_vec(), vec![None, Some("x\n,\"y\""), None, None])]);
        let mut r = csv::Reader::from_reader(csv.as_bytes());
        let header: Vec<String> = r.headers().unwrap().iter().map(str::to_owned).collect();
        assert_eq!(header[0], "time");
        assert_eq!(&header[1..], names);
        let rows: Vec<csv::StringRecord> = r.records().map(Result::unwrap).collect();
        assert_eq!(rows.len(), 2);
        for (i, v) in values.iter().enumerate() {
            assert_eq!(rows[0][i + 1].parse::<f64>().unwrap().to_bits(), v.to_bits(), "{}", &rows[0][i + 1]);
        }
        assert_eq!(&rows[1][2], "x\n,\"y\"");
    }

    /// The rows of numbers, written as they are, and the rows with texts, through the `csv`
    /// crate, in any order: byte for byte what the `csv` crate's writer makes of the same
    /// fields (the numbers' texts as [`write_number`] gives them).
    #[test]
    fn rows_are_what_the_csv_crates_writer_writes() {
        let names = ["a,b.c", "q.\"x\"", "plain.v"];
        let rows: Vec<Row> = vec![
            (0.0, vec![1.0, -0.0, f64::NAN], vec![]),
            (0.1, vec![2.5e-7, 0.0, 1e300], vec![None, Some("say \"hi\""), None]),
            (0.2, vec![f64::INFINITY, -3.25, 7.0], vec![]),
            (0.3, vec![0.0, 0.0, 0.0], vec![Some(""), Some("two\nlines"), Some("")]),
            (0.4, vec![f64::MIN_POSITIVE, 123_456.789, -1e-300], vec![]),
        ];
        let mut w = csv::WriterBuilder::new().terminator(csv::Terminator::Any(b'\n')).quote_style(csv::QuoteStyle::Necessary).from_writer(Vec::new());
        w.write_record(std::iter::once("time").chain(names)).unwrap();
        for (t, values, texts) in &rows {
            let mut fields = vec![csv_number(*t)];
            for (i, v) in values.iter().enumerate() {
                fields.push(texts.get(i).copied().flatten().map_or_else(|| csv_number(*v), str::to_owned));
            }
            w.write_record(&fields).unwrap();
        }
        let reference = String::from_utf8(w.into_inner().unwrap()).unwrap();
        assert_eq!(written(&names, &rows), reference);
    }

    /// A row with fewer values than the header is an error.
    #[test]
    fn a_short_row_is_an_error() {
        let mut buf = Vec::new();
        let mut r = CsvRecorder::new(&mut buf);
        r.header(&["a".to_owned(), "b".to_owned()]).unwrap();
        assert_eq!(r.row(0.0, &[1.0]).unwrap_err().to_string(), "a row of 2 fields, where the header has 3");
        assert!(r.row_text(0.0, &[1.0, 2.0, 3.0], &[]).is_err());
        r.row(0.0, &[1.0, 2.0]).unwrap();
    }

    /// The text std's formatter gives (`Display` over 1e-5 <= |v| < 1e16, `LowerExp` beyond):
    /// the independent reference of [`write_number`]'s.
    fn std_text(v: f64) -> String {
        if v == 0.0 || !v.is_finite() || (1e-5..1e16).contains(&v.abs()) { format!("{v}") } else { format!("{v:e}") }
    }

    /// Every number written as std's formatter writes it: the edges of the range without an
    /// exponent, integers, subnormals, the extremes, a tie between two shortest texts
    /// (0.87213897705078125, the bits below), a million doubles of random bits and a million of
    /// the magnitudes results.csv holds with 1 to 53 significant bits (a 64-bit xorshift, fixed
    /// seed).
    #[test]
    fn numbers_are_written_as_std_writes_them() {
        let mut s = String::new();
        let mut check = |v: f64| {
            write_number(&mut s, v);
            assert_eq!(s, std_text(v), "bits {:#018x}", v.to_bits());
        };
        let down = |v: f64| f64::from_bits(v.to_bits() - 1);
        for v in [0.0, 1e-5, down(1e-5), 1e16, down(1e16), 1.0, 12.0, f64::from_bits(0x3feb_e890_0000_0000), 0.5, 0.375, 2.5, 9_007_199_254_740_991.0, 1e15, 9_007_199_254_740_993.0, 0.1, 0.3, 5e-324, f64::MIN_POSITIVE, down(f64::MIN_POSITIVE), f64::MAX, 1e300, 1e-300, 123_456.789, 2.5e-7] {
            check(v);
            check(-v);
        }
        let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        for _ in 0..1_000_000 {
            check(f64::from_bits(next()));
            // a magnitude in 1e-8 ..= 1e8, a sign, and 1 to 53 significant bits
            let m = (next() >> 11) as f64 / (1u64 << 53) as f64;
            let e = (next() % 33) as i32 - 16;
            let keep = 1 + next() % 53;
            let v = f64::from_bits((m * 10f64.powi(e / 2)).to_bits() & !((1u64 << (53 - keep)) - 1));
            check(if next() & 1 == 0 { v } else { -v });
        }
    }

    #[test]
    fn a_number_reuses_its_buffer() {
        let mut s = String::with_capacity(32);
        let p = s.as_ptr();
        for v in [1.0, -1.234_567_890_123_456_7e-300, f64::MAX, f64::NAN, 0.1] {
            write_number(&mut s, v);
            if v.is_nan() {
                assert_eq!(s, "NaN");
            } else {
                assert_eq!(s.parse::<f64>().unwrap().to_bits(), v.to_bits(), "{s}");
            }
        }
        assert_eq!(s.as_ptr(), p, "the buffer was reallocated");
    }
}
