//! `vkxform apply` under faults: OUT's mode, read-only, linked and special OUTs, full and
//! unwritable filesystems, signals mid-run, concurrent runs, FIFOs and standard streams.
//! Every failure must leave OUT as it was, IN unchanged and no temporary file behind.

mod files;

use files::{listing, text};
use std::fs;
use std::io::Write;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

const SHIFT: &[&str] = &["--translate", "1,0,0"];

fn vkxform() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_vkxform"));
    c.env("VKXFORM_VALIDATION", "1");
    c
}

fn apply(input: &Path, output: &Path, extra: &[&str]) -> Output {
    vkxform()
        .args(["apply", "--quiet"])
        .arg(input)
        .arg(output)
        .args(SHIFT)
        .args(extra)
        .output()
        .expect("run vkxform")
}

/// xyz32 bytes of `n` points (i, 2i, 3i).
fn xyz32(n: usize) -> Vec<u8> {
    (0..n)
        .flat_map(|i| [i as f32, 2.0 * i as f32, 3.0 * i as f32])
        .flat_map(f32::to_le_bytes)
        .collect()
}

/// `xyz32(n)` moved by `SHIFT`.
fn xyz32_shifted(n: usize) -> Vec<u8> {
    (0..n)
        .flat_map(|i| [i as f32 + 1.0, 2.0 * i as f32, 3.0 * i as f32])
        .flat_map(f32::to_le_bytes)
        .collect()
}

fn mode(p: &Path) -> u32 {
    fs::metadata(p).expect("metadata").permissions().mode() & 0o7777
}

/// Checks a failed run: exit `code`, stderr containing `parts`.
#[track_caller]
fn failed(out: &Output, code: i32, parts: &[&str]) -> String {
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(code), "stderr: {err}");
    for p in parts {
        assert!(err.contains(p), "stderr lacks {p:?}: {err}");
    }
    err
}

#[test]
fn overwritten_out_keeps_its_mode_and_read_only_needs_force() {
    let d = tempfile::tempdir().expect("tempdir");
    let input = d.path().join("a.xyz32");
    fs::write(&input, xyz32(5)).expect("write");
    let out = d.path().join("p.xyz32");
    fs::write(&out, b"old").expect("write");
    fs::set_permissions(&out, fs::Permissions::from_mode(0o600)).expect("chmod");
    let o = apply(&input, &out, &[]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert_eq!(mode(&out), 0o600);
    assert_eq!(fs::read(&out).expect("read"), xyz32_shifted(5));

    fs::write(&out, b"old").expect("write");
    fs::set_permissions(&out, fs::Permissions::from_mode(0o444)).expect("chmod");
    failed(&apply(&input, &out, &[]), 1, &["p.xyz32", "read-only", "--force"]);
    assert_eq!(fs::read(&out).expect("read"), b"old");
    let o = apply(&input, &out, &["--force"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert_eq!(
        (mode(&out), fs::read(&out).expect("read")),
        (0o444, xyz32_shifted(5))
    );
    assert_eq!(listing(d.path()), vec!["a.xyz32", "p.xyz32"]);
}

#[test]
fn linked_same_and_special_outs() {
    let d = tempfile::tempdir().expect("tempdir");
    let input = d.path().join("a.xyz32");
    fs::write(&input, xyz32(4)).expect("write");
    // A link to another file: written through, the link kept.
    let target = d.path().join("t.xyz32");
    fs::write(&target, b"old").expect("write");
    let link = d.path().join("l.xyz32");
    std::os::unix::fs::symlink("t.xyz32", &link).expect("symlink");
    let o = apply(&input, &link, &[]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert!(fs::symlink_metadata(&link)
        .expect("lstat")
        .file_type()
        .is_symlink());
    assert_eq!(fs::read(&target).expect("read"), xyz32_shifted(4));
    // OUT == IN, and OUT a link to IN.
    failed(&apply(&input, &input, &[]), 1, &["same file"]);
    let to_in = d.path().join("in.xyz32");
    std::os::unix::fs::symlink("a.xyz32", &to_in).expect("symlink");
    failed(&apply(&input, &to_in, &[]), 1, &["same file"]);
    assert_eq!(fs::read(&input).expect("read"), xyz32(4));
    // A FIFO and a device.
    let fifo = d.path().join("f.xyz32");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .is_ok_and(|s| s.success()));
    failed(&apply(&input, &fifo, &[]), 1, &["f.xyz32", "FIFO"]);
    let dev = d.path().join("null.xyz32");
    std::os::unix::fs::symlink("/dev/null", &dev).expect("symlink");
    failed(&apply(&input, &dev, &[]), 1, &["device"]);
    let mut want = vec![
        "a.xyz32",
        "f.xyz32",
        "in.xyz32",
        "l.xyz32",
        "null.xyz32",
        "t.xyz32",
    ];
    want.sort();
    assert_eq!(listing(d.path()), want);
}

#[test]
fn missing_and_unwritable_folders() {
    let d = tempfile::tempdir().expect("tempdir");
    let input = d.path().join("a.xyz32");
    fs::write(&input, xyz32(4)).expect("write");
    failed(
        &apply(&input, &d.path().join("no/such/o.xyz32"), &[]),
        1,
        &["no/such", "No such file"],
    );
    let ro = d.path().join("ro");
    fs::create_dir(&ro).expect("mkdir");
    // Root writes into a mode 555 folder anyway: a read-only mount is what stops it.
    let mounted = Tmpfs::mount(&ro, "ro,size=64k");
    if mounted.is_none() {
        fs::set_permissions(&ro, fs::Permissions::from_mode(0o555)).expect("chmod");
    }
    failed(&apply(&input, &ro.join("o.xyz32"), &[]), 1, &["ro/o.xyz32"]);
    assert_eq!(listing(&ro), Vec::<String>::new());
    drop(mounted);
    fs::set_permissions(&ro, fs::Permissions::from_mode(0o755)).expect("chmod");
}

/// A tmpfs mounted for one test (root only); unmounted on drop.
struct Tmpfs(PathBuf);

impl Tmpfs {
    fn mount(at: &Path, options: &str) -> Option<Tmpfs> {
        let ok = Command::new("mount")
            .args(["-t", "tmpfs", "-o", options, "tmpfs"])
            .arg(at)
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        ok.then(|| Tmpfs(at.to_path_buf()))
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

#[test]
fn a_full_filesystem_fails_cleanly() {
    let d = tempfile::tempdir().expect("tempdir");
    let input = d.path().join("a.xyz32");
    fs::write(&input, xyz32(100_000)).expect("write");
    let small = d.path().join("small");
    fs::create_dir(&small).expect("mkdir");
    let Some(_mounted) = Tmpfs::mount(&small, "size=256k") else {
        eprintln!("skipping: cannot mount a small tmpfs here (needs root and mount rights)");
        return;
    };
    let out = small.join("o.xyz32");
    fs::write(&out, b"precious").expect("write");
    failed(&apply(&input, &out, &[]), 1, &["o.xyz32", "No space left"]);
    assert_eq!(fs::read(&out).expect("read"), b"precious");
    assert_eq!(listing(&small), vec!["o.xyz32"]);
}

/// Starts `apply` on a large input into `out` and waits until it is writing its temporary
/// file. The caller waits on the child it returns.
#[allow(clippy::zombie_processes)]
fn start_big_run(dir: &Path, input: &Path, out: &Path) -> Child {
    let mut child = vkxform()
        .args(["apply", "--quiet", "--chunk", "20000"])
        .arg(input)
        .arg(out)
        .args(SHIFT)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        let writing = fs::read_dir(dir).expect("read_dir").any(|e| {
            let e = e.expect("entry");
            e.file_name().to_string_lossy().ends_with(".pointio-tmp")
                && e.metadata().is_ok_and(|m| m.len() > 0)
        });
        if writing {
            return child;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            panic!("the run never wrote its temporary file");
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}

#[test]
fn sigint_and_sigterm_remove_the_temporary_and_leave_out_untouched() {
    let d = tempfile::tempdir().expect("tempdir");
    let n = 6_000_000;
    let input = d.path().join("big.xyz32");
    fs::write(&input, xyz32(n)).expect("write");
    let out = d.path().join("o.xyz32");
    for (signal, code) in [("-INT", 130), ("-TERM", 143)] {
        fs::write(&out, b"precious").expect("write");
        let child = start_big_run(d.path(), &input, &out);
        let killed = Command::new("kill")
            .arg(signal)
            .arg(child.id().to_string())
            .status();
        assert!(killed.is_ok_and(|s| s.success()));
        let o = child.wait_with_output().expect("wait");
        let err = failed(&o, code, &["interrupted"]);
        assert!(err.contains(&signal[1..]), "{err}");
        assert_eq!(fs::read(&out).expect("read"), b"precious");
        assert_eq!(listing(d.path()), vec!["big.xyz32", "o.xyz32"], "{signal}");
    }
}

#[test]
fn a_killed_runs_temporary_is_removed_by_the_next_run() {
    let d = tempfile::tempdir().expect("tempdir");
    let input = d.path().join("a.xyz32");
    fs::write(&input, xyz32(3)).expect("write");
    // PIDs above the kernel's limit (4194304 at most) never run.
    let stale = d.path().join(".o.xyz32.4194399-0.pointio-tmp");
    fs::write(&stale, b"half").expect("write");
    let o = apply(&input, &d.path().join("o.xyz32"), &[]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert!(
        text(&o.stderr).contains("removed") && text(&o.stderr).contains("4194399"),
        "{}",
        text(&o.stderr)
    );
    assert_eq!(listing(d.path()), vec!["a.xyz32", "o.xyz32"]);
}

#[test]
fn two_concurrent_runs_into_one_out_leave_one_whole_output() {
    let d = tempfile::tempdir().expect("tempdir");
    let (na, nb) = (300_000, 200_000);
    let a = d.path().join("a.xyz32");
    let b = d.path().join("b.xyz32");
    fs::write(&a, xyz32(na)).expect("write");
    fs::write(&b, xyz32(nb)).expect("write");
    let out = d.path().join("o.xyz32");
    for _ in 0..3 {
        let run = |input: &Path| {
            vkxform()
                .args(["apply", "--quiet", "--chunk", "10000"])
                .arg(input)
                .arg(&out)
                .args(SHIFT)
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .expect("spawn")
        };
        let (ca, cb) = (run(&a), run(&b));
        for c in [ca, cb] {
            let o = c.wait_with_output().expect("wait");
            assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
        }
        let got = fs::read(&out).expect("read");
        assert!(
            got == xyz32_shifted(na) || got == xyz32_shifted(nb),
            "OUT is neither run's whole output"
        );
        assert_eq!(listing(d.path()), vec!["a.xyz32", "b.xyz32", "o.xyz32"]);
    }
}

/// A PLY (ASCII) of `xyz32(n)`'s points.
fn ply_ascii(n: usize) -> String {
    let mut s = format!(
        "ply\nformat ascii 1.0\nelement vertex {n}\nproperty float x\nproperty float y\nproperty float z\n\
         end_header\n"
    );
    for i in 0..n {
        s.push_str(&format!("{} {} {}\n", i, 2 * i, 3 * i));
    }
    s
}

#[test]
fn a_fifo_input_is_read_once() {
    let d = tempfile::tempdir().expect("tempdir");
    let fifo = d.path().join("in.ply");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .is_ok_and(|s| s.success()));
    let body = ply_ascii(50);
    let writer = {
        let fifo = fifo.clone();
        std::thread::spawn(move || fs::write(&fifo, body))
    };
    let out = d.path().join("o.xyz32");
    let mut child = vkxform()
        .args(["apply", "--quiet"])
        .arg(&fifo)
        .arg(&out)
        .args(SHIFT)
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    let deadline = Instant::now() + Duration::from_secs(60);
    while child.try_wait().expect("wait").is_none() {
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("apply hangs on a FIFO input");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(writer.join().is_ok_and(|r| r.is_ok()));
    assert_eq!(child.wait().expect("wait").code(), Some(0));
    assert_eq!(fs::read(&out).expect("read"), xyz32_shifted(50));
}

#[test]
fn standard_input_and_output() {
    let mut child = vkxform()
        .args(["apply", "--quiet", "-", "-", "--format", "ply"])
        .args(SHIFT)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    let body = ply_ascii(20);
    let mut stdin = child.stdin.take().expect("stdin");
    let feed = std::thread::spawn(move || stdin.write_all(body.as_bytes()));
    let o = child.wait_with_output().expect("wait");
    assert!(feed.join().is_ok_and(|r| r.is_ok()));
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let shifted = ply_ascii(20).replacen("\n0 0 0\n", "\n1 0 0\n", 1);
    assert!(text(&o.stdout).starts_with(&shifted[..shifted.find("end_header").unwrap_or(0)]));
    assert!(
        text(&o.stdout).contains("\n1 0 0\n2 2 3\n"),
        "{}",
        text(&o.stdout)
    );
    assert!(text(&o.stderr).contains("wrote -"), "{}", text(&o.stderr));
    // xyz32 needs a file: its point count is its size.
    let o = vkxform()
        .args(["apply", "--quiet", "-", "o.ply", "--format", "xyz32"])
        .args(SHIFT)
        .stdin(Stdio::null())
        .output()
        .expect("run");
    failed(&o, 1, &["xyz32", "seekable"]);
}

#[test]
fn ascii_out_of_range_values_and_cameras_through_the_cli() {
    let d = tempfile::tempdir().expect("tempdir");
    let input = d.path().join("a.ply");
    let h = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n\
             property float z\nend_header\n";
    fs::write(&input, format!("{h}1 2 3\n4 1e400 6\n")).expect("write");
    failed(
        &apply(&input, &d.path().join("o.ply"), &[]),
        1,
        &["a.ply", "line 9", "1e400"],
    );
    assert_eq!(listing(d.path()), vec!["a.ply"]);

    let cam = "ply\nformat ascii 1.0\nelement camera 1\nproperty float view_px\nproperty float view_py\n\
               property float view_pz\nproperty float x_axisx\nproperty float x_axisy\n\
               property float x_axisz\nproperty float y_axisx\nproperty float y_axisy\n\
               property float y_axisz\nproperty float z_axisx\nproperty float z_axisy\n\
               property float z_axisz\nproperty float focal\nelement vertex 1\nproperty float x\n\
               property float y\nproperty float z\nend_header\n1 2 3 1 0 0 0 1 0 0 0 1 50\n1 0 0\n";
    fs::write(&input, cam).expect("write");
    let out = d.path().join("o.ply");
    let o = vkxform()
        .args(["apply", "--quiet"])
        .arg(&input)
        .arg(&out)
        .args(["--rotate-axis", "0,0,1", "--angle", "90", "--translate", "1,0,0"])
        .output()
        .expect("run");
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let got = text(&fs::read(&out).expect("read"));
    let lines: Vec<&str> = got.lines().collect();
    let nums = |l: &str| {
        l.split(' ')
            .map(|t| t.parse::<f32>().unwrap_or(f32::NAN))
            .collect::<Vec<_>>()
    };
    let close =
        |a: &[f32], b: &[f32]| a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-5);
    let want = [-1.0, 1.0, 3.0, 0.0, 1.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 50.0];
    assert!(close(&nums(lines[lines.len() - 2]), &want), "camera: {got}");
    assert!(
        close(&nums(lines[lines.len() - 1]), &[1.0, 1.0, 0.0]),
        "point: {got}"
    );
    // Without its pose fields the camera stays as it was, with a warning.
    fs::write(&input, cam.replace("view_px", "view_qx")).expect("write");
    let o = apply(&input, &out, &[]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert!(
        text(&o.stderr).contains("warning") && text(&o.stderr).contains("camera"),
        "{}",
        text(&o.stderr)
    );
}

#[test]
fn bench_refuses_zero_runs_a_bad_json_path_and_too_much_memory_before_running() {
    let bench = |args: &[&str]| vkxform().arg("bench").args(args).output().expect("run bench");
    let o = bench(&["--runs", "0", "--op", "affine", "--n", "1K"]);
    failed(&o, 2, &["--runs", "0"]);
    let t = Instant::now();
    let o = bench(&["--json", "/no/such/dir/r.json", "--op", "affine", "--n", "1K"]);
    failed(&o, 1, &["/no/such/dir/r.json"]);
    assert!(
        text(&o.stdout).is_empty(),
        "ran before checking --json: {}",
        text(&o.stdout)
    );
    let o = bench(&["--op", "slerp", "--n", "4G"]);
    failed(&o, 1, &["memory", "available"]);
    assert!(t.elapsed() < Duration::from_secs(30));
}
