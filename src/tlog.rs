//! The .tlog traffic log: each record is an 8-byte big-endian microsecond Unix timestamp
//! followed by one raw MAVLink frame (the format MAVProxy writes and pymavlink reads).
//! Every record is flushed as it is written, so a killed process loses at most one frame.
use std::fs::File;
use std::io::{self, BufWriter, Read, Write};
use std::path::Path;

/// Capacity of the channel between the links and the log writer.
pub const TAP_CAPACITY: usize = 4096;

/// An open .tlog.
pub struct TlogWriter {
    out: BufWriter<File>,
    frames: u64,
}

impl TlogWriter {
    /// Creates (truncates) `path`, making its folder if needed.
    ///
    /// # Errors
    /// The file or folder cannot be created.
    pub fn create(path: &Path) -> io::Result<Self> {
        if let Some(d) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(d)?;
        }
        Ok(TlogWriter { out: BufWriter::new(File::create(path)?), frames: 0 })
    }

    /// Appends one record and flushes it.
    ///
    /// # Errors
    /// The write failed.
    pub fn write(&mut self, t_us: u64, frame: &[u8]) -> io::Result<()> {
        self.out.write_all(&t_us.to_be_bytes())?;
        self.out.write_all(frame)?;
        self.out.flush()?;
        self.frames += 1;
        Ok(())
    }

    /// Records written.
    pub fn frames(&self) -> u64 {
        self.frames
    }
}

/// Reads a .tlog back into (timestamp µs, frame bytes) records. A cut-off last record is
/// dropped.
///
/// # Errors
/// The file cannot be read.
pub fn read(path: &Path) -> io::Result<Vec<(u64, Vec<u8>)>> {
    let mut data = Vec::new();
    File::open(path)?.read_to_end(&mut data)?;
    let mut out = Vec::new();
    let mut i = 0;
    while i + 8 + 12 <= data.len() {
        let t = u64::from_be_bytes(data[i..i + 8].try_into().expect("8 bytes"));
        let f = &data[i + 8..];
        let len = match f[0] {
            0xFD => 12 + f[1] as usize + if f[2] & 1 != 0 { 13 } else { 0 },
            0xFE => 8 + f[1] as usize,
            _ => break,
        };
        if f.len() < len {
            break;
        }
        out.push((t, f[..len].to_vec()));
        i += 8 + len;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use ccdrl_mav::codec;
    use ccdrl_mav::messages::statustext;
    use mavlink::dialects::common::MavSeverity;
    use mavlink::MavHeader;

    #[test]
    fn written_records_read_back_with_their_timestamps() {
        let dir = std::env::temp_dir().join(format!("ccdrl-tlog-{}", std::process::id()));
        let path = dir.join("t.tlog");
        let h = MavHeader { system_id: 1, component_id: 191, sequence: 0 };
        let f = codec::encode(h, &statustext(MavSeverity::MAV_SEVERITY_INFO, "hello"), None);
        let mut w = TlogWriter::create(&path).unwrap();
        w.write(1_700_000_000_000_001, f.as_slice()).unwrap();
        w.write(1_700_000_000_000_002, f.as_slice()).unwrap();
        let r = read(&path).unwrap();
        assert_eq!(r.len(), 2);
        assert_eq!(r[1].0, 1_700_000_000_000_002);
        assert_eq!(r[0].1, f.as_slice());
        let _ = std::fs::remove_dir_all(dir);
    }
}
