//! ZIP archives through the `zip` crate: every file entry of an FMU read into memory (stored and deflated
//! entries; each entry's CRC-32 and size checked as it is read), and a stored-entry writer for building
//! test FMUs.

use std::io::{Cursor, Read, Write};
use std::path::Path;

/// One file in an archive.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    /// Path inside the archive (`/`-separated).
    pub name: String,
    /// Contents.
    pub data: Vec<u8>,
}

/// Every file entry of a ZIP archive (directories skipped), each checked against its CRC-32.
pub fn read(bytes: &[u8]) -> Result<Vec<Entry>, String> {
    let bad = |m: String| format!("not a readable ZIP archive: {m}");
    let mut zip = zip::ZipArchive::new(Cursor::new(bytes)).map_err(|e| bad(one_line(&e)))?;
    let mut out = Vec::with_capacity(zip.len());
    for i in 0..zip.len() {
        let mut f = zip.by_index(i).map_err(|e| bad(one_line(&e)))?;
        if f.is_dir() {
            continue;
        }
        let name = f.name().map_err(|e| bad(one_line(&e)))?.replace('\\', "/");
        if f.encrypted() {
            return Err(bad(format!("`{name}` is encrypted")));
        }
        let mut data = Vec::with_capacity(usize::try_from(f.size()).unwrap_or(0).min(1 << 26));
        // Read to the end, where the reader compares the CRC-32 and the size with the headers'.
        f.read_to_end(&mut data)
            .map_err(|e| bad(format!("`{name}`: {}", one_line(&e))))?;
        out.push(Entry { name, data });
    }
    Ok(out)
}

/// Reads an archive file.
pub fn read_file(path: &Path) -> Result<Vec<Entry>, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    read(&bytes)
}

/// A ZIP archive of `entries`, stored without compression.
pub fn write(entries: &[Entry]) -> Vec<u8> {
    let mut zip = zip::ZipWriter::new(Cursor::new(Vec::new()));
    let opts =
        zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
    for e in entries {
        // Writing into memory cannot fail but for an entry over 4 GiB, which no test FMU has.
        zip.start_file(e.name.as_str(), opts)
            .and_then(|()| zip.write_all(&e.data).map_err(Into::into))
            .expect("writing a ZIP archive into memory");
    }
    zip.finish()
        .expect("writing a ZIP archive into memory")
        .into_inner()
}

/// An error's text on one line (an inflate error may carry several).
fn one_line(e: &dyn std::fmt::Display) -> String {
    e.to_string().lines().next().unwrap_or_default().to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_written_archive_reads_back() {
        let e = vec![
            Entry {
                name: "modelDescription.xml".into(),
                data: b"<x/>".to_vec(),
            },
            Entry {
                name: "binaries/linux64/m.so".into(),
                data: vec![1, 2, 3, 0, 255],
            },
        ];
        assert_eq!(read(&write(&e)).unwrap(), e);
        assert!(
            read(b"not a zip")
                .unwrap_err()
                .contains("not a readable ZIP archive")
        );
    }

    #[test]
    fn a_corrupted_entry_fails_its_crc_check() {
        // The stored bytes of one entry changed after writing: the CRC-32 in the headers, computed by
        // the writer over the original bytes (the check value of "123456789" is 0xCBF43926), no longer
        // matches.
        let e = vec![Entry {
            name: "a.txt".into(),
            data: b"123456789".to_vec(),
        }];
        let mut z = write(&e);
        let crc = 0xCBF4_3926u32.to_le_bytes();
        assert!(
            z.windows(4).any(|w| w == crc),
            "the writer's CRC is the standard one"
        );
        let at = z.windows(9).position(|w| w == b"123456789").unwrap();
        z[at] = b'0';
        let err = read(&z).unwrap_err();
        assert!(err.contains("a.txt") && !err.contains('\n'), "{err}");
    }
}
