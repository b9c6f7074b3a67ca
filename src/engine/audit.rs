//! Reading the audit trail (`audit.jsonl`) from its end: the newest entries without reading
//! the whole file, and its line count, taken once and then kept up to date by the appends.

use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::Path;

use super::store::AuditEntry;

/// Bytes read per step backwards from the end of the trail.
const CHUNK: u64 = 64 * 1024;

/// The last `limit` complete lines of `f` (oldest first), reading backwards from the end in
/// [`CHUNK`] steps until `limit` line breaks are in hand or the start is reached. A last line
/// without its line break (an append cut short) is not complete and not returned.
pub fn tail_lines(f: &mut File, limit: usize) -> std::io::Result<Vec<String>> {
    let len = f.metadata()?.len();
    let mut pos = len;
    let mut buf: Vec<u8> = Vec::new();
    // Line breaks in `buf`: the last `limit` lines need `limit` breaks after the one that
    // ends the line before them (or the start of the file).
    while pos > 0 && buf.iter().filter(|&&b| b == b'\n').count() <= limit {
        let step = CHUNK.min(pos);
        pos -= step;
        f.seek(SeekFrom::Start(pos))?;
        let mut chunk = vec![0u8; step as usize];
        f.read_exact(&mut chunk)?;
        chunk.extend_from_slice(&buf);
        buf = chunk;
    }
    // Drop an unterminated tail, then split; the first piece is partial unless at the start.
    let end = buf.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    let mut lines: Vec<&[u8]> = buf[..end].split(|&b| b == b'\n').collect();
    lines.pop(); // the empty piece after the last break
    if pos > 0 && !lines.is_empty() {
        lines.remove(0);
    }
    let skip = lines.len().saturating_sub(limit);
    Ok(lines[skip..]
        .iter()
        .map(|l| String::from_utf8_lossy(l).into_owned())
        .collect())
}

/// Complete lines (line breaks) in `f`, read in [`CHUNK`] pieces without parsing.
pub fn count_lines(f: &mut File) -> std::io::Result<usize> {
    f.seek(SeekFrom::Start(0))?;
    let mut chunk = vec![0u8; CHUNK as usize];
    let mut n = 0;
    loop {
        let got = f.read(&mut chunk)?;
        if got == 0 {
            return Ok(n);
        }
        n += chunk[..got].iter().filter(|&&b| b == b'\n').count();
    }
}

/// Parses trail lines; a line that does not parse is skipped with a warning (a crash can
/// leave a line cut short, which the next append then ends).
pub fn parse(path: &Path, lines: &[String]) -> Vec<AuditEntry> {
    lines
        .iter()
        .filter_map(|l| match serde_json::from_str::<AuditEntry>(l) {
            Ok(e) => Some(e),
            Err(e) => {
                tracing::warn!(file = %path.display(), error = %e, "skipping an audit line");
                None
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    fn file_with(text: &str) -> File {
        let mut f = tempfile::tempfile().unwrap();
        f.write_all(text.as_bytes()).unwrap();
        f
    }

    #[test]
    fn tail_across_chunks_and_cut_lines() {
        // Lines of varying length, together several chunks long.
        let lines: Vec<String> = (0..20_000)
            .map(|i| format!("{i}:{}", "x".repeat(i % 37)))
            .collect();
        let text = lines.join("\n") + "\n";
        assert!(text.len() as u64 > 3 * CHUNK);
        let mut f = file_with(&text);
        for limit in [0, 1, 2, 999, 5_000, 19_999, 20_000, 25_000] {
            let want = &lines[lines.len().saturating_sub(limit)..];
            assert_eq!(tail_lines(&mut f, limit).unwrap(), want, "limit {limit}");
        }
        assert_eq!(count_lines(&mut f).unwrap(), 20_000);
        // A last line without its break is not returned (nor counted).
        let mut f = file_with(&(text.clone() + "{\"cut"));
        assert_eq!(tail_lines(&mut f, 2).unwrap(), &lines[19_998..]);
        assert_eq!(count_lines(&mut f).unwrap(), 20_000);
        assert!(tail_lines(&mut file_with(""), 5).unwrap().is_empty());
        assert_eq!(tail_lines(&mut file_with("a\nb\n"), 5).unwrap(), ["a", "b"]);
    }
}
