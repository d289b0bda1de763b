//! What happens to OUT: its mode kept, read-only and special files refused, symbolic links
//! written through, stale temporary files removed, cancellation leaving nothing behind.

use super::common::*;
use crate::io::{remove_stale_temps, transcode, transcode_files, FormatError, ReadOptions, Reader};
use crate::io::{TranscodeError, WriteOptions, Writer};
use std::convert::Infallible;
use std::fs;
use std::os::unix::fs::PermissionsExt;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

fn mode(p: &Path) -> u32 {
    fs::metadata(p).expect("metadata").permissions().mode() & 0o7777
}

fn copy_over(input: &Path, output: &Path, force: bool) -> Result<(), TranscodeError<Infallible>> {
    let write = WriteOptions { force };
    transcode_files(
        input,
        output,
        ReadOptions::default(),
        write,
        |_| Ok(()),
        |_, _| {},
    )
    .map(|_| ())
}

#[test]
fn overwritten_out_keeps_its_mode() {
    let d = tmp();
    let input = write(d.path(), "a.xyz32", &xyz_bytes(&positions(3)));
    let out = write(d.path(), "p.xyz32", b"old");
    for m in [0o600, 0o640, 0o755] {
        fs::set_permissions(&out, fs::Permissions::from_mode(m)).expect("chmod");
        copy_over(&input, &out, false).expect("overwrite");
        assert_eq!(mode(&out), m);
        assert_eq!(fs::read(&out).expect("read"), xyz_bytes(&positions(3)));
    }
}

#[test]
fn read_only_out_is_refused_unless_forced() {
    let d = tmp();
    let input = write(d.path(), "a.xyz32", &xyz_bytes(&positions(3)));
    let out = write(d.path(), "p.xyz32", b"old");
    fs::set_permissions(&out, fs::Permissions::from_mode(0o444)).expect("chmod");
    let e = copy_over(&input, &out, false).expect_err("read-only");
    assert!(
        matches!(e, TranscodeError::Format(FormatError::OutputRefused { .. })),
        "{e}"
    );
    assert!(
        e.to_string().contains("read-only") && e.to_string().contains("--force"),
        "{e}"
    );
    assert_eq!(fs::read(&out).expect("read"), b"old");
    assert_eq!(listing(d.path()), vec!["a.xyz32", "p.xyz32"]);
    copy_over(&input, &out, true).expect("forced");
    assert_eq!(fs::read(&out).expect("read"), xyz_bytes(&positions(3)));
    assert_eq!(mode(&out), 0o444);
}

#[test]
fn a_symlinked_out_is_written_through_to_its_target() {
    let d = tmp();
    fs::create_dir(d.path().join("real")).expect("mkdir");
    let input = write(d.path(), "a.xyz32", &xyz_bytes(&positions(2)));
    let target = write(&d.path().join("real"), "t.xyz32", b"old");
    let link = d.path().join("l.xyz32");
    std::os::unix::fs::symlink("real/t.xyz32", &link).expect("symlink");
    copy_over(&input, &link, false).expect("through the link");
    assert!(fs::symlink_metadata(&link)
        .expect("lstat")
        .file_type()
        .is_symlink());
    assert_eq!(fs::read(&target).expect("read"), xyz_bytes(&positions(2)));
    assert_eq!(listing(&d.path().join("real")), vec!["t.xyz32"]);
    // A link to IN is IN.
    let to_in = d.path().join("in.xyz32");
    std::os::unix::fs::symlink("a.xyz32", &to_in).expect("symlink");
    let e = copy_over(&input, &to_in, false).expect_err("same file");
    assert!(
        matches!(e, TranscodeError::Format(FormatError::SameFile { .. })),
        "{e}"
    );
    assert_eq!(fs::read(&input).expect("read"), xyz_bytes(&positions(2)));
}

#[test]
fn a_fifo_or_device_out_is_refused() {
    let d = tmp();
    let input = write(d.path(), "a.xyz32", &xyz_bytes(&positions(2)));
    let fifo = d.path().join("f.xyz32");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    assert!(made.is_ok_and(|s| s.success()), "mkfifo");
    let e = Writer::create(&fifo, WriteOptions::default())
        .err()
        .expect("fifo refused");
    assert!(e.to_string().contains("FIFO"), "{e}");
    let dev = d.path().join("null.xyz32");
    std::os::unix::fs::symlink("/dev/null", &dev).expect("symlink");
    let e = copy_over(&input, &dev, false).expect_err("device refused");
    assert!(e.to_string().contains("device"), "{e}");
    assert_eq!(listing(d.path()), vec!["a.xyz32", "f.xyz32", "null.xyz32"]);
}

#[test]
fn stale_temporaries_of_dead_processes_are_removed() {
    let d = tmp();
    // PIDs above the kernel's limit (4194304 at most) never run.
    let dead = ".o.ply.4194399-0.pointio-tmp";
    let mine = format!(".o.ply.{}-7.pointio-tmp", std::process::id());
    for name in [dead, &mine, ".o.ply.1-0.pointio-tmp", "o.ply"] {
        write(d.path(), name, b"x");
    }
    let removed = remove_stale_temps(d.path()).expect("scan");
    assert_eq!(removed, vec![d.path().join(dead)]);
    let mut want = vec![
        mine.clone(),
        ".o.ply.1-0.pointio-tmp".to_string(),
        "o.ply".to_string(),
    ];
    want.sort();
    assert_eq!(listing(d.path()), want);
}

#[test]
fn cancelling_leaves_no_temporary_and_out_untouched() {
    let d = tmp();
    let input = write(d.path(), "a.xyz32", &xyz_bytes(&positions(50)));
    let out = write(d.path(), "o.xyz32", b"precious");
    let cancel = Arc::new(AtomicBool::new(false));
    let options = ReadOptions {
        chunk_points: 10,
        cancel: Some(cancel.clone()),
        ..ReadOptions::default()
    };
    let r = Reader::open(&input, options).expect("open");
    let mut w = Writer::create(&out, WriteOptions::default()).expect("create");
    let mut chunks = 0;
    let e = transcode(
        r,
        &mut w,
        |_| {
            chunks += 1;
            cancel.store(chunks == 2, Ordering::Relaxed);
            Ok::<(), Infallible>(())
        },
        |_, _| {},
    )
    .expect_err("cancelled");
    assert!(matches!(e, TranscodeError::Cancelled), "{e}");
    assert_eq!(chunks, 2);
    drop(w);
    assert_eq!(fs::read(&out).expect("read"), b"precious");
    assert_eq!(listing(d.path()), vec!["a.xyz32", "o.xyz32"]);
}
