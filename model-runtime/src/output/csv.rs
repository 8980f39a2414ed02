//! Streaming CSV for time series.
//!
//! Hand-written rather than the `csv` crate because the guarantee we need is about
//! *when* bytes reach the file, not about quoting: rows are formatted into a buffer and
//! handed to the OS only as whole rows, at most every `FLUSH_INTERVAL` (or 64 KiB), so a
//! run killed at any moment leaves header + complete rows, losing at most the last
//! fraction of a second. A failed write is rolled back to the last complete row.

use std::fs::File;
use std::io::{self, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use super::OutputError;

const FLUSH_INTERVAL: Duration = Duration::from_millis(100);
const FLUSH_BYTES: usize = 64 * 1024;

/// Where rows go: a writer that can cut itself back to a known length after a failed write.
pub trait Sink: Write {
    fn rollback(&mut self, len: u64) -> io::Result<()>;
    fn sync(&mut self) -> io::Result<()>;
}

impl Sink for File {
    fn rollback(&mut self, len: u64) -> io::Result<()> {
        self.set_len(len)?;
        self.seek(SeekFrom::Start(len)).map(|_| ())
    }

    fn sync(&mut self) -> io::Result<()> {
        self.sync_data()
    }
}

pub struct CsvWriter<S: Sink = File> {
    sink: S,
    path: PathBuf,
    columns: usize,
    pending: String,
    /// Bytes known to be in the sink, all of them whole rows.
    committed: u64,
    rows: u64,
    last_flush: Instant,
    broken: bool,
}

impl CsvWriter<File> {
    /// Create (truncate) `path` and write the header at once, so even a run that dies
    /// before its first sample leaves a readable file.
    pub fn create(path: impl AsRef<Path>, header: &[impl AsRef<str>]) -> Result<Self, OutputError> {
        let path = path.as_ref();
        let file = File::create(path).map_err(|e| OutputError::io(path, e))?;
        CsvWriter::with_sink(file, path, header)
    }
}

impl<S: Sink> CsvWriter<S> {
    /// `path` is only used in messages.
    pub(crate) fn with_sink(
        sink: S,
        path: impl Into<PathBuf>,
        header: &[impl AsRef<str>],
    ) -> Result<Self, OutputError> {
        let path = path.into();
        let names: Vec<&str> = header.iter().map(|h| h.as_ref()).collect();
        let bad = |message: String| OutputError::Header {
            path: path.clone(),
            message,
        };
        if names.is_empty() {
            return Err(bad("no columns".to_string()));
        }
        for (i, n) in names.iter().enumerate() {
            if n.is_empty() {
                return Err(bad(format!("column {} has an empty name", i + 1)));
            }
            if names[..i].contains(n) {
                return Err(bad(format!("column `{n}` appears twice")));
            }
        }
        let mut pending = names.iter().map(|n| quote(n)).collect::<Vec<_>>().join(",");
        pending.push('\n');
        let mut w = CsvWriter {
            sink,
            path,
            columns: names.len(),
            pending,
            committed: 0,
            rows: 0,
            last_flush: Instant::now(),
            broken: false,
        };
        w.flush()?;
        Ok(w)
    }

    pub fn columns(&self) -> usize {
        self.columns
    }

    /// Rows accepted so far (some may still be buffered).
    pub fn rows(&self) -> u64 {
        self.rows
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Append one row. Non-finite values are written as `NaN`, `inf`, `-inf`.
    pub(crate) fn write_row(&mut self, row: &[f64]) -> Result<(), OutputError> {
        if self.broken {
            return Err(OutputError::Broken {
                path: self.path.clone(),
            });
        }
        if row.len() != self.columns {
            return Err(OutputError::RowLength {
                path: self.path.clone(),
                row: self.rows + 1,
                expected: self.columns,
                found: row.len(),
            });
        }
        for (i, &x) in row.iter().enumerate() {
            if i > 0 {
                self.pending.push(',');
            }
            format_value(x, &mut self.pending);
        }
        self.pending.push('\n');
        self.rows += 1;
        if self.pending.len() >= FLUSH_BYTES || self.last_flush.elapsed() >= FLUSH_INTERVAL {
            self.flush()?;
        }
        Ok(())
    }

    /// Hand all buffered rows to the OS. On failure the sink is cut back to the last
    /// complete row and the writer refuses further rows.
    pub fn flush(&mut self) -> Result<(), OutputError> {
        if self.broken {
            return Err(OutputError::Broken {
                path: self.path.clone(),
            });
        }
        self.last_flush = Instant::now();
        if self.pending.is_empty() {
            return Ok(());
        }
        let result = self
            .sink
            .write_all(self.pending.as_bytes())
            .and_then(|_| self.sink.flush());
        match result {
            Ok(()) => {
                self.committed += self.pending.len() as u64;
                self.pending.clear();
                Ok(())
            }
            Err(e) => {
                self.broken = true;
                self.pending.clear();
                // Best effort: if even the rollback fails the error below still reports the cause.
                let _ = self.sink.rollback(self.committed);
                Err(OutputError::io(self.path.clone(), e))
            }
        }
    }

    /// Flush and sync to disk; returns the number of data rows written.
    pub fn finish(mut self) -> Result<u64, OutputError> {
        self.flush()?;
        self.sink
            .sync()
            .map_err(|e| OutputError::io(self.path.clone(), e))?;
        Ok(self.rows)
    }
}

impl<S: Sink> Drop for CsvWriter<S> {
    /// An early return or unwinding panic still leaves every row computed so far.
    fn drop(&mut self) {
        if !self.broken {
            let _ = self.flush();
        }
    }
}

fn quote(name: &str) -> String {
    if name.contains([',', '"', '\n', '\r']) || name.trim() != name {
        format!("\"{}\"", name.replace('"', "\"\""))
    } else {
        name.to_string()
    }
}

/// Shortest text that parses back to exactly `x`; exponent form outside [1e-4, 1e15) so
/// tiny deflections do not become 300-digit decimals.
pub fn format_value(x: f64, out: &mut String) {
    use std::fmt::Write as _;
    let a = x.abs();
    if x == 0.0 {
        out.push('0');
    } else if x.is_nan() {
        out.push_str("NaN");
    } else if x.is_infinite() {
        out.push_str(if x > 0.0 { "inf" } else { "-inf" });
    } else if !may_tie(x) {
        // The shortest digits that read back as `x`, from zmij, laid out as std's `{}` and
        // `{:e}` lay them out: std's float formatting was most of a long run's CPU
        // (docs/performance.md, "Output"). Where no tie is possible the two agree. zmij
        // writes fixed notation for [1e-5, 1e16) with a `.0` on integers, and `1.5e-7`,
        // `1e+16` outside it; its text is copied with those two differences removed.
        let mut buffer = zmij::Buffer::new();
        let text = buffer.format_finite(x);
        if (1e-4..1e15).contains(&a) {
            out.push_str(text.strip_suffix(".0").unwrap_or(text));
        } else if let Some(e) = text.find('e') {
            let (mantissa, exponent) = text.split_at(e + 1);
            out.push_str(mantissa);
            out.push_str(exponent.strip_prefix('+').unwrap_or(exponent));
        } else {
            // [1e-5, 1e-4) and [1e15, 1e16): fixed in zmij's text, exponent form here.
            let d = Decimal::parse(text);
            if d.negative {
                out.push('-');
            }
            exponent_layout(d.digits(), d.exponent, out);
        }
    } else {
        // Writing to a String cannot fail.
        let _ = if (1e-4..1e15).contains(&a) {
            write!(out, "{x}")
        } else {
            write!(out, "{x:e}")
        };
    }
}

/// Whether two shortest round-trip candidates can be equally close to `x`, where zmij
/// and std break the tie differently (1658206780088562.25: zmij …622e15, std …623e15).
/// A tie needs the exact decimal expansion to end in a 5 just past the 16th or 17th
/// significant digit, so at most 18 digits. x = m·2^-k (m odd) has the digits of m·5^k,
/// at least log10(m) + k·log10(5) of them: values with most of their 52 fraction bits in use
/// (all a simulation prints) have 19 or more and take the fast path.
fn may_tie(x: f64) -> bool {
    let bits = x.to_bits();
    let (biased, fraction) = (((bits >> 52) & 0x7ff) as i64, bits & ((1 << 52) - 1));
    let (mantissa, exponent) = if biased == 0 {
        (fraction, -1074)
    } else {
        (fraction | (1 << 52), biased - 1075)
    };
    let zeros = mantissa.trailing_zeros();
    let (m, e) = (mantissa >> zeros, exponent + i64::from(zeros));
    if e >= 0 {
        // An integer: ending in 5 means odd, so below 2^53 and exact in 16 digits.
        return false;
    }
    let bits_of_m = 64 - i64::from(m.leading_zeros());
    let fewest_digits =
        (bits_of_m - 1) as f64 * std::f64::consts::LOG10_2 + (-e) as f64 * 0.698_970_004_336_018_8;
    fewest_digits < 18.0
}

/// A finite, non-zero ±d1.d2…dn × 10^exponent, with d1 and dn not 0 (n ≤ 17 for an f64).
struct Decimal {
    negative: bool,
    digits: [u8; 24],
    len: usize,
    exponent: i32,
}

impl Decimal {
    /// Reads zmij's text (`-1.25e-7`, `0.001`, `1e16`, `123.0`).
    fn parse(text: &str) -> Decimal {
        let bytes = text.as_bytes();
        let negative = bytes.first() == Some(&b'-');
        let body = if negative { &bytes[1..] } else { bytes };
        let (mantissa, exp_text) = match body.iter().position(|&b| b == b'e' || b == b'E') {
            Some(i) => (&body[..i], &body[i + 1..]),
            None => (body, &b""[..]),
        };
        let (exp_sign, exp_digits) = match exp_text.first() {
            Some(b'-') => (-1, &exp_text[1..]),
            Some(b'+') => (1, &exp_text[1..]),
            _ => (1, exp_text),
        };
        let exp = exp_sign
            * exp_digits
                .iter()
                .fold(0i32, |e, &b| e * 10 + i32::from(b - b'0'));
        let mut d = Decimal {
            negative,
            digits: [0; 24],
            len: 0,
            exponent: 0,
        };
        // Digits before the point, and zeros before the first significant digit.
        let (mut integer_digits, mut leading_zeros, mut seen_point) = (0i32, 0i32, false);
        for &b in mantissa {
            if b == b'.' {
                seen_point = true;
                continue;
            }
            if !seen_point {
                integer_digits += 1;
            }
            if d.len == 0 && b == b'0' {
                leading_zeros += 1;
            } else if d.len < d.digits.len() {
                d.digits[d.len] = b;
                d.len += 1;
            }
        }
        while d.len > 1 && d.digits[d.len - 1] == b'0' {
            d.len -= 1;
        }
        d.exponent = integer_digits - 1 - leading_zeros + exp;
        d
    }

    fn digits(&self) -> &[u8] {
        &self.digits[..self.len]
    }
}

fn push_digits(digits: &[u8], out: &mut String) {
    // ASCII digits only (from zmij's output).
    out.extend(digits.iter().map(|&b| char::from(b)));
}

/// `{:e}`'s layout: `d.ddde-7`, `1e20`.
fn exponent_layout(digits: &[u8], exponent: i32, out: &mut String) {
    push_digits(&digits[..1], out);
    if digits.len() > 1 {
        out.push('.');
        push_digits(&digits[1..], out);
    }
    out.push('e');
    let mut itoa = itoa::Buffer::new();
    out.push_str(itoa.format(exponent));
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What `format_value` printed before it used zmij: std's shortest round-trip
    /// formatting, plain inside [1e-4, 1e15), exponent outside. An independent formatter.
    fn std_format(x: f64) -> String {
        let a = x.abs();
        if x == 0.0 {
            "0".into()
        } else if x.is_nan() {
            "NaN".into()
        } else if x.is_infinite() {
            if x > 0.0 { "inf" } else { "-inf" }.into()
        } else if (1e-4..1e15).contains(&a) {
            format!("{x}")
        } else {
            format!("{x:e}")
        }
    }

    #[test]
    fn values_print_as_std_prints_them() {
        let mut edge = vec![
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.1,
            0.2,
            0.3,
            1e-4,
            9.999999999999999e-5,
            1e15,
            999999999999999.9,
            1e-5,
            1.5e-5,
            123.0,
            1234567890123456.0,
            1e16,
            1e21,
            1e22,
            1e300,
            5e-324,
            f64::MIN_POSITIVE,
            f64::MAX,
            f64::MIN,
            f64::EPSILON,
            std::f64::consts::PI,
            2.0f64.powi(53),
            2.0f64.powi(-20),
            0.000123456789,
            100.0,
            1000.5,
            0.5,
            12.0e-3,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        // Every binary exponent, with random mantissas (a fixed xorshift: reproducible).
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        for _ in 0..400_000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            edge.push(f64::from_bits(state));
            // And where a simulation's values live, 1e-9 to 1e9.
            let unit = (state >> 11) as f64 / (1u64 << 53) as f64;
            edge.push((unit * 41.4 - 20.7).exp() * if state & 1 == 0 { 1.0 } else { -1.0 });
        }
        // Short decimals, where the layout's zero padding matters.
        for k in -30..30 {
            for m in [1.0, 1.5, 12.0, 123.25, 7.0e-3] {
                edge.push(m * 10f64.powi(k));
            }
        }
        let mut out = String::new();
        for x in edge {
            out.clear();
            format_value(x, &mut out);
            assert_eq!(out, std_format(x), "bits {:#x}", x.to_bits());
        }
    }

    /// An in-memory sink that accepts `budget` bytes, then fails mid-write like a full disk.
    struct FlakySink {
        data: Vec<u8>,
        budget: usize,
    }

    impl Write for FlakySink {
        fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
            if self.budget == 0 {
                return Err(io::Error::other("disk full"));
            }
            let n = buf.len().min(self.budget);
            self.data.extend_from_slice(&buf[..n]);
            self.budget -= n;
            Ok(n)
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    impl Sink for FlakySink {
        fn rollback(&mut self, len: u64) -> io::Result<()> {
            self.data.truncate(len as usize);
            Ok(())
        }
        fn sync(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn values_round_trip_exactly() {
        for x in [
            0.0,
            1.0,
            -2.5,
            1e-300,
            3.0e-7,
            0.1,
            1.0 / 3.0,
            6.02e23,
            -1e15,
            f64::MIN_POSITIVE,
            f64::MAX,
        ] {
            let mut s = String::new();
            format_value(x, &mut s);
            assert_eq!(s.parse::<f64>().unwrap(), x, "{s}");
            assert!(s.len() <= 24, "{s}");
        }
        let mut s = String::new();
        format_value(f64::NAN, &mut s);
        format_value(f64::NEG_INFINITY, &mut s);
        assert_eq!(s, "NaN-inf");
    }

    #[test]
    fn failed_write_leaves_only_whole_rows() {
        // Budget ends in the middle of the second flush.
        let sink = FlakySink {
            data: Vec::new(),
            budget: 70,
        };
        let mut w = CsvWriter::with_sink(sink, "mem.csv", &["t", "x"]).unwrap();
        w.write_row(&[0.0, 1.5]).unwrap();
        w.flush().unwrap();
        for i in 0..20 {
            let _ = w.write_row(&[i as f64 * 0.125, -3.25]);
        }
        assert!(w.flush().is_err());
        assert!(matches!(
            w.write_row(&[1.0, 2.0]),
            Err(OutputError::Broken { .. })
        ));
        let text = String::from_utf8(w.sink.data.clone()).unwrap();
        assert_eq!(text, "t,x\n0,1.5\n");
    }

    #[test]
    fn header_is_validated_and_quoted() {
        let sink = || FlakySink {
            data: Vec::new(),
            budget: usize::MAX,
        };
        assert!(matches!(
            CsvWriter::with_sink(sink(), "m", &["t", "t"]),
            Err(OutputError::Header { .. })
        ));
        assert!(matches!(
            CsvWriter::with_sink(sink(), "m", &[""]),
            Err(OutputError::Header { .. })
        ));
        let w = CsvWriter::with_sink(sink(), "m", &["t", "a,b", "say \"hi\""]).unwrap();
        assert_eq!(
            String::from_utf8(w.sink.data.clone()).unwrap(),
            "t,\"a,b\",\"say \"\"hi\"\"\"\n"
        );
        let mut w = w;
        assert!(matches!(
            w.write_row(&[1.0]),
            Err(OutputError::RowLength {
                expected: 3,
                found: 1,
                ..
            })
        ));
    }
}
