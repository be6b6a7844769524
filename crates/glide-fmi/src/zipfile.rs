//! A minimal ZIP reader (stored and deflated entries, no ZIP64, no encryption) and a stored-entry writer:
//! what unpacking an FMU and building test FMUs need, without a zip crate.

use std::path::Path;

/// One file in an archive.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    /// Path inside the archive (`/`-separated).
    pub name: String,
    /// Contents.
    pub data: Vec<u8>,
}

fn u16_at(b: &[u8], i: usize) -> Option<usize> {
    Some(u16::from_le_bytes(b.get(i..i + 2)?.try_into().ok()?) as usize)
}
fn u32_at(b: &[u8], i: usize) -> Option<usize> {
    Some(u32::from_le_bytes(b.get(i..i + 4)?.try_into().ok()?) as usize)
}

/// CRC-32 (IEEE 802.3, as ZIP uses).
pub fn crc32(data: &[u8]) -> u32 {
    let mut table = [0u32; 256];
    for (i, t) in table.iter_mut().enumerate() {
        let mut c = i as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
        *t = c;
    }
    let mut c = !0u32;
    for &b in data {
        c = table[((c ^ b as u32) & 0xFF) as usize] ^ (c >> 8);
    }
    !c
}

/// Every file entry of a ZIP archive (directories skipped).
pub fn read(bytes: &[u8]) -> Result<Vec<Entry>, String> {
    let bad = |m: &str| format!("not a readable ZIP archive: {m}");
    // End of central directory: the last signature 0x06054b50 within the final 64 KiB + 22 bytes.
    let min = bytes.len().saturating_sub(22 + 65_535);
    let eocd = (min..=bytes.len().saturating_sub(22))
        .rev()
        .find(|&i| bytes[i..i + 4] == [0x50, 0x4b, 0x05, 0x06])
        .ok_or_else(|| bad("no end-of-central-directory record"))?;
    let count = u16_at(bytes, eocd + 10).ok_or_else(|| bad("truncated"))?;
    let mut p = u32_at(bytes, eocd + 16).ok_or_else(|| bad("truncated"))?;
    if count == 0xFFFF || p == 0xFFFF_FFFF {
        return Err(bad("ZIP64 archives are not supported"));
    }
    let mut out = Vec::with_capacity(count);
    for _ in 0..count {
        if bytes.get(p..p + 4) != Some(&[0x50, 0x4b, 0x01, 0x02]) {
            return Err(bad("broken central directory"));
        }
        let flags = u16_at(bytes, p + 8).ok_or_else(|| bad("truncated"))?;
        let method = u16_at(bytes, p + 10).ok_or_else(|| bad("truncated"))?;
        let csize = u32_at(bytes, p + 20).ok_or_else(|| bad("truncated"))?;
        let usize_ = u32_at(bytes, p + 24).ok_or_else(|| bad("truncated"))?;
        let nlen = u16_at(bytes, p + 28).ok_or_else(|| bad("truncated"))?;
        let xlen = u16_at(bytes, p + 30).ok_or_else(|| bad("truncated"))?;
        let clen = u16_at(bytes, p + 32).ok_or_else(|| bad("truncated"))?;
        let local = u32_at(bytes, p + 42).ok_or_else(|| bad("truncated"))?;
        let name = bytes
            .get(p + 46..p + 46 + nlen)
            .ok_or_else(|| bad("truncated name"))?;
        let name = String::from_utf8_lossy(name).replace('\\', "/");
        p += 46 + nlen + xlen + clen;
        if flags & 1 != 0 {
            return Err(bad(&format!("`{name}` is encrypted")));
        }
        if name.ends_with('/') {
            continue;
        }
        if bytes.get(local..local + 4) != Some(&[0x50, 0x4b, 0x03, 0x04]) {
            return Err(bad(&format!("broken local header of `{name}`")));
        }
        let ln = u16_at(bytes, local + 26).ok_or_else(|| bad("truncated"))?;
        let lx = u16_at(bytes, local + 28).ok_or_else(|| bad("truncated"))?;
        let start = local + 30 + ln + lx;
        let raw = bytes
            .get(start..start + csize)
            .ok_or_else(|| bad(&format!("`{name}` runs past the end")))?;
        let data = match method {
            0 => raw.to_vec(),
            8 => miniz_oxide::inflate::decompress_to_vec_with_limit(raw, usize_.max(1) * 2 + 1024)
                .map_err(|e| bad(&format!("`{name}`: inflate failed: {e:?}")))?,
            m => {
                return Err(bad(&format!(
                    "`{name}`: compression method {m} is not supported"
                )));
            }
        };
        if data.len() != usize_ {
            return Err(bad(&format!("`{name}`: size mismatch")));
        }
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
    let mut out = Vec::new();
    let mut central = Vec::new();
    for e in entries {
        let off = out.len() as u32;
        let crc = crc32(&e.data);
        let n = e.name.as_bytes();
        let mut h = Vec::new();
        h.extend([0x50, 0x4b, 0x03, 0x04]);
        h.extend(20u16.to_le_bytes()); // version needed
        h.extend(0u16.to_le_bytes()); // flags
        h.extend(0u16.to_le_bytes()); // stored
        h.extend(0u32.to_le_bytes()); // time, date
        h.extend(crc.to_le_bytes());
        h.extend((e.data.len() as u32).to_le_bytes());
        h.extend((e.data.len() as u32).to_le_bytes());
        h.extend((n.len() as u16).to_le_bytes());
        h.extend(0u16.to_le_bytes());
        out.extend(&h);
        out.extend(n);
        out.extend(&e.data);
        central.extend([0x50, 0x4b, 0x01, 0x02]);
        central.extend(20u16.to_le_bytes()); // made by
        central.extend(&h[4..30]);
        central.extend(0u16.to_le_bytes()); // comment length
        central.extend(0u16.to_le_bytes()); // disk
        central.extend(0u16.to_le_bytes()); // internal attributes
        central.extend(0u32.to_le_bytes()); // external attributes
        central.extend(off.to_le_bytes());
        central.extend(n);
    }
    let cd_off = out.len() as u32;
    out.extend(&central);
    out.extend([0x50, 0x4b, 0x05, 0x06, 0, 0, 0, 0]);
    out.extend((entries.len() as u16).to_le_bytes());
    out.extend((entries.len() as u16).to_le_bytes());
    out.extend((central.len() as u32).to_le_bytes());
    out.extend(cd_off.to_le_bytes());
    out.extend(0u16.to_le_bytes());
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32_of_the_standard_check_string() {
        // The CRC-32 check value of "123456789" is 0xCBF43926 (ITU-T V.42 / ISO 3309).
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
    }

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
                .contains("end-of-central-directory")
        );
    }
}
