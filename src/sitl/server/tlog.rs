//! The shared tlog writer.

use super::*;

/// Shared tlog writer: 8-byte big-endian µs since the Unix epoch, then the
/// raw frame (the format MAVProxy writes and `mavlogdump.py` reads).
#[derive(Debug, Clone)]
pub struct Tlog {
    w: Arc<Mutex<std::io::BufWriter<std::fs::File>>>,
}

impl Tlog {
    /// Create (truncate) the file.
    pub fn create(path: &std::path::Path) -> std::io::Result<Self> {
        let f = std::fs::File::create(path)?;
        Ok(Self {
            w: Arc::new(Mutex::new(std::io::BufWriter::new(f))),
        })
    }

    pub(super) fn write(&self, frame: &[u8]) {
        let us = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map(|d| d.as_micros() as u64)
            .unwrap_or(0);
        if let Ok(mut w) = self.w.lock() {
            let _ = w.write_all(&us.to_be_bytes());
            let _ = w.write_all(frame);
        }
    }

    /// Flush to disk.
    pub fn flush(&self) {
        if let Ok(mut w) = self.w.lock() {
            let _ = w.flush();
        }
    }
}
