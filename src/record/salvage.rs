//! Closing a recording after a write error (a full disk, a file-size limit, an I/O
//! error): the writer cannot finish the file (the summary would not fit, or the writer's
//! state is lost), so the file is cut back to the end of its last successful flush, where
//! it ends on a whole record, and closed there with a Data End record, a Footer that says
//! "no summary section" and the closing magic. Cutting back frees the space of the chunk
//! that did not fit, so the 50 closing bytes almost always fit where the chunk did not.
//!
//! The result is a complete MCAP file (spec: the summary section is optional; readers scan
//! it linearly) holding everything recorded up to the last flush (the run loop flushes at
//! least every simulated second and every 2 s of wall time, and writes its checkpoint
//! right after, so a checkpoint and the recording end at the same time).

use super::RecordError;
use std::fs::File;
use std::io::{Seek, SeekFrom, Write};
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

/// Data End opcode (MCAP spec).
const OP_DATA_END: u8 = 0x0F;
/// Footer opcode (MCAP spec).
const OP_FOOTER: u8 = 0x02;

/// The closing bytes of a file without summary: Data End (data section CRC 0: not
/// computed), Footer (summary start 0 and summary offset start 0: none; CRC 0), magic.
pub fn closing_records() -> Vec<u8> {
    let mut b = Vec::with_capacity(50);
    b.push(OP_DATA_END);
    b.extend_from_slice(&4u64.to_le_bytes());
    b.extend_from_slice(&0u32.to_le_bytes());
    b.push(OP_FOOTER);
    b.extend_from_slice(&20u64.to_le_bytes());
    b.extend_from_slice(&0u64.to_le_bytes());
    b.extend_from_slice(&0u64.to_le_bytes());
    b.extend_from_slice(&0u32.to_le_bytes());
    b.extend_from_slice(mcap::MAGIC);
    b
}

/// The writer thread's means to close the file after an error: its own handle on the
/// file and the length at the last successful flush.
pub struct Salvage {
    file: Option<File>,
    /// Bytes handed to the file so far (the sink's high-water mark).
    written: Arc<AtomicU64>,
    /// File length at the last successful flush (0: none yet).
    good: u64,
}

impl Salvage {
    /// A salvage for the recording open as `file`, whose sink counts into `written`.
    pub fn new(file: &File, written: Arc<AtomicU64>) -> Salvage {
        Salvage {
            file: file.try_clone().ok(),
            written,
            good: 0,
        }
    }

    /// Called after a flush succeeded: the file holds whole records up to here.
    pub fn mark(&mut self) {
        self.good = self.written.load(Ordering::Relaxed);
    }

    /// Cuts the file back to the last mark and closes it there; returns `error` wrapped
    /// in [`RecordError::Salvaged`] when that worked, `error` itself when there is no
    /// mark (nothing was flushed) or the cut failed too.
    pub fn close(self, path: &Path, error: RecordError) -> RecordError {
        let Some(mut f) = self.file else {
            return error;
        };
        if self.good == 0 {
            return error;
        }
        let cut = (|| {
            f.set_len(self.good)?;
            f.seek(SeekFrom::Start(self.good))?;
            f.write_all(&closing_records())?;
            f.sync_all()
        })();
        match cut {
            Ok(()) => RecordError::Salvaged {
                path: path.to_path_buf(),
                kept: self.good + closing_records().len() as u64,
                source: Box::new(error),
            },
            Err(_) => error,
        }
    }
}
