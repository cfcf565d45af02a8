//! A look at a plugin file before `dlopen` maps it: an ELF image whose program headers or
//! loadable segments reach past the end of the file (a truncated copy, an interrupted
//! build) would be mapped anyway, and touching the missing pages kills the host with
//! SIGBUS inside the loader. Only ELF is checked; other formats go to the loader as they
//! are.

use std::io::{Read, Seek, SeekFrom};
use std::path::Path;

/// `PT_LOAD`: a segment mapped from the file.
const PT_LOAD: u64 = 1;

/// Why the file at `path` cannot be a loadable library, or `None` when nothing is wrong
/// as far as the headers tell (or it is not ELF).
pub(super) fn truncated_elf(path: &Path) -> Option<String> {
    let mut f = std::fs::File::open(path).ok()?;
    let len = f.metadata().ok()?.len();
    let mut head = [0u8; 64];
    let n = f.read(&mut head).ok()?;
    if n < 4 || head[..4] != *b"\x7fELF" {
        return None;
    }
    let short = |what: &str| {
        Some(format!(
            "truncated ELF file ({len} bytes): {what} lies past its end"
        ))
    };
    let wide = match head.get(4) {
        Some(1) => false,
        Some(2) => true,
        _ => return Some("not a valid ELF file (unknown class)".into()),
    };
    let little = head.get(5) == Some(&1);
    let header_len = if wide { 64 } else { 52 };
    if (n as u64) < header_len {
        return short("the ELF header");
    }
    let u16_at = |b: &[u8], at: usize| {
        let v = [b[at], b[at + 1]];
        u64::from(if little {
            u16::from_le_bytes(v)
        } else {
            u16::from_be_bytes(v)
        })
    };
    let u32_at = |b: &[u8], at: usize| {
        let v = [b[at], b[at + 1], b[at + 2], b[at + 3]];
        u64::from(if little {
            u32::from_le_bytes(v)
        } else {
            u32::from_be_bytes(v)
        })
    };
    let u64_at = |b: &[u8], at: usize| {
        let mut v = [0u8; 8];
        v.copy_from_slice(&b[at..at + 8]);
        if little {
            u64::from_le_bytes(v)
        } else {
            u64::from_be_bytes(v)
        }
    };
    let word = |b: &[u8], at32: usize, at64: usize| {
        if wide {
            u64_at(b, at64)
        } else {
            u32_at(b, at32)
        }
    };
    let (phoff, phentsize, phnum) = (
        word(&head, 28, 32),
        u16_at(&head, if wide { 54 } else { 42 }),
        u16_at(&head, if wide { 56 } else { 44 }),
    );
    let table_end = phoff.checked_add(phentsize.checked_mul(phnum)?)?;
    if table_end > len {
        return short("the program header table");
    }
    if phentsize < if wide { 56 } else { 32 } || phnum == 0 {
        return None; // the loader itself refuses such a file cleanly
    }
    let mut table = vec![0u8; (phentsize * phnum) as usize];

    f.seek(SeekFrom::Start(phoff)).ok()?;
    f.read_exact(&mut table).ok()?;
    for k in 0..phnum as usize {
        let h = &table[k * phentsize as usize..];
        if u32_at(h, 0) != PT_LOAD {
            continue;
        }
        let (offset, filesz) = if wide {
            (u64_at(h, 8), u64_at(h, 32))
        } else {
            (u32_at(h, 4), u32_at(h, 16))
        };
        if offset.checked_add(filesz).is_none_or(|end| end > len) {
            return short(&format!("loadable segment {k}"));
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_truncated_copy_of_a_real_library_is_caught_and_the_whole_one_passes() {
        // The test binary itself is an ELF file with loadable segments (on Linux).
        let me = std::env::current_exe().unwrap();
        let bytes = std::fs::read(&me).unwrap();
        if bytes.get(..4) != Some(b"\x7fELF") {
            return; // not an ELF platform
        }
        let dir = tempfile::tempdir().unwrap();
        let whole = dir.path().join("whole");
        std::fs::write(&whole, &bytes).unwrap();
        assert_eq!(truncated_elf(&whole), None);
        // Headers whole, segments cut (debug information at the end would not be loaded:
        // cutting only that is harmless, and passes).
        let cut = dir.path().join("cut");
        std::fs::write(&cut, &bytes[..4096]).unwrap();
        let why = truncated_elf(&cut).expect("caught");
        assert!(why.contains("truncated ELF"), "{why}");
        let tiny = dir.path().join("tiny");
        std::fs::write(&tiny, &bytes[..40]).unwrap();
        assert!(truncated_elf(&tiny).is_some());
        let text = dir.path().join("text");
        std::fs::write(&text, b"not a library").unwrap();
        assert_eq!(truncated_elf(&text), None);
    }
}
