//! A persistent TOC cache for crazyflie-lib: the log and param tables of
//! contents (about 300 parameters fetched one round trip each) are kept in
//! files keyed by the firmware's TOC CRC, so every connection after the
//! first skips the fetch. One small file per key, written atomically
//! (temporary file, then rename); a cache that cannot be read or written is
//! only slower, never an error.

use crazyflie_lib::TocCache;
use std::path::{Path, PathBuf};

/// TOCs stored under one directory (`~/.cache/impedancegpt/toc` by default).
#[derive(Debug, Clone)]
pub struct FileTocCache {
    dir: PathBuf,
}

impl FileTocCache {
    pub fn new(dir: impl Into<PathBuf>) -> FileTocCache {
        FileTocCache { dir: dir.into() }
    }

    /// The default place, if the platform has a cache directory.
    pub fn default_dir() -> Option<PathBuf> {
        dirs::cache_dir().map(|d| d.join("impedancegpt").join("toc"))
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    fn path(&self, key: &[u8]) -> PathBuf {
        self.dir.join(format!("{}.json", hex::encode(key)))
    }
}

impl TocCache for FileTocCache {
    fn get_toc(&self, key: &[u8]) -> Option<String> {
        std::fs::read_to_string(self.path(key)).ok()
    }

    fn store_toc(&self, key: &[u8], toc: &str) {
        let path = self.path(key);
        if std::fs::create_dir_all(&self.dir).is_err() {
            return;
        }
        let tmp = path.with_extension(format!("tmp{}", std::process::id()));
        if std::fs::write(&tmp, toc).is_ok() && std::fs::rename(&tmp, &path).is_err() {
            let _ = std::fs::remove_file(&tmp);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stores_and_reads_back_by_key() {
        let dir = tempfile::tempdir().unwrap();
        let c = FileTocCache::new(dir.path().join("toc"));
        assert_eq!(c.get_toc(&[1, 2, 3]), None);
        c.store_toc(&[1, 2, 3], "{\"a\":1}");
        assert_eq!(c.get_toc(&[1, 2, 3]).as_deref(), Some("{\"a\":1}"));
        assert_eq!(c.get_toc(&[1, 2, 4]), None);
        // An unwritable place is only a miss.
        let bad = FileTocCache::new("/proc/no/such/dir");
        bad.store_toc(&[1], "x");
        assert_eq!(bad.get_toc(&[1]), None);
    }
}
