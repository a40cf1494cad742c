//! Output safety: special files are refused, transactions are all-or-nothing. One test function:
//! the transaction state is process-wide, so its steps must not run in parallel.

use std::path::Path;

use hdrkit_core::Radiance;
use hdrkit_io::{check_output, create_output_dir, write_atomic_bytes, OutputTransaction};

fn files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn outputs_are_checked_and_all_or_nothing() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();

    // Links and folders are never replaced; a missing folder is named.
    std::fs::write(dir.join("target.bin"), b"keep").unwrap();
    std::os::unix::fs::symlink(dir.join("target.bin"), dir.join("link.bin")).unwrap();
    let e = write_atomic_bytes(&dir.join("link.bin"), b"x").unwrap_err();
    assert!(e.to_string().contains("symbolic link"), "{e}");
    assert_eq!(std::fs::read(dir.join("target.bin")).unwrap(), b"keep");
    assert!(check_output(dir).is_err());
    let e = check_output(&dir.join("no/such.exr")).unwrap_err();
    assert!(e.to_string().contains("no"), "{e}");
    if std::process::Command::new("mkfifo")
        .arg(dir.join("fifo"))
        .status()
        .is_ok_and(|s| s.success())
    {
        let e = check_output(&dir.join("fifo")).unwrap_err();
        assert!(e.to_string().contains("FIFO"), "{e}");
        let e = hdrkit_io::read_radiance(&dir.join("fifo")).unwrap_err();
        assert!(e.to_string().contains("fifo"), "{e}");
    }

    // Outside a transaction, writing a file twice is the caller's choice.
    write_atomic_bytes(&dir.join("twice.txt"), b"1").unwrap();
    write_atomic_bytes(&dir.join("twice.txt"), b"2").unwrap();

    // A dropped transaction removes what it wrote and the folders it made.
    let before = files(dir);
    {
        let _tx = OutputTransaction::begin();
        create_output_dir(&dir.join("new/deeper")).unwrap();
        write_atomic_bytes(&dir.join("new/deeper/a.txt"), b"a").unwrap();
        write_atomic_bytes(&dir.join("b.txt"), b"b").unwrap();
        assert!(!dir.join("b.txt").exists(), "staged until commit");
        // Read back before the commit: from the staged copy.
        let img = Radiance::from_vec(1, 1, 1, vec![2.0]).unwrap();
        hdrkit_io::write_radiance(&dir.join("m.pfm"), &img).unwrap();
        assert_eq!(
            hdrkit_io::read_radiance(&dir.join("m.pfm")).unwrap().data(),
            &[2.0]
        );
        // Inside a transaction: no second write of a file, no write over an input.
        assert!(write_atomic_bytes(&dir.join("b.txt"), b"c").is_err());
        let e = write_atomic_bytes(&dir.join("m.pfm"), b"c").unwrap_err();
        assert!(e.to_string().contains("already written"), "{e}");
        hdrkit_io::read_response(&dir.join("twice.txt")).unwrap_err();
        let e = write_atomic_bytes(&dir.join("twice.txt"), b"3").unwrap_err();
        assert!(e.to_string().contains("input"), "{e}");
    }
    assert_eq!(files(dir), before, "nothing left behind");
    assert_eq!(std::fs::read(dir.join("twice.txt")).unwrap(), b"2");

    // A committed one renames everything into place.
    let tx = OutputTransaction::begin();
    create_output_dir(&dir.join("out")).unwrap();
    write_atomic_bytes(&dir.join("out/a.txt"), b"a").unwrap();
    write_atomic_bytes(&dir.join("c.txt"), b"c").unwrap();
    tx.commit().unwrap();
    assert_eq!(std::fs::read(dir.join("out/a.txt")).unwrap(), b"a");
    assert_eq!(std::fs::read(dir.join("c.txt")).unwrap(), b"c");
    assert!(!files(dir).iter().any(|f| f.contains(".tmp")));
}
