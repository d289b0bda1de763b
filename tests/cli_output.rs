//! The output rules `vkxform apply` and `vkxform animate` share, each case run through both
//! commands: a symbolic link is written through, a read-only OUT needs --force (and keeps
//! its mode), a directory, FIFO or device is refused, OUT may not be the input, a signal
//! mid-run leaves OUT as it was, and no case leaves a temporary file behind.

mod characters;
mod files;

use characters::gltf::{write, Write};
use characters::{character, Shape, ALL};
use files::{listing, text};
use std::fs;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// One of the two commands, with its input written into a folder.
#[derive(Clone, Copy, Debug)]
enum Cmd {
    Apply,
    Animate,
}

impl Cmd {
    const BOTH: [Cmd; 2] = [Cmd::Apply, Cmd::Animate];

    /// The extension of its output.
    fn ext(self) -> &'static str {
        match self {
            Cmd::Apply => "xyz32",
            Cmd::Animate => "npy",
        }
    }

    /// Writes its input into `dir` and returns the input's path.
    fn input(self, dir: &Path) -> PathBuf {
        match self {
            Cmd::Apply => {
                let p = dir.join("in.xyz32");
                let pts: Vec<u8> = (0..300).flat_map(|i| (i as f32).to_le_bytes()).collect();
                fs::write(&p, pts).expect("write");
                p
            }
            Cmd::Animate => {
                let p = dir.join("model.glb");
                let shape = Shape {
                    nodes: 8,
                    vertices: 60,
                    scale: true,
                    interpolations: ALL,
                };
                fs::write(&p, write(&character(3, shape), Write::default()).glb()).expect("write");
                p
            }
        }
    }

    /// The command writing `out` from `input`, with `extra` arguments.
    fn command(self, input: &Path, out: &Path, extra: &[&str]) -> Command {
        let mut c = Command::new(env!("CARGO_BIN_EXE_vkxform"));
        c.env("VKXFORM_VALIDATION", "1");
        match self {
            Cmd::Apply => {
                c.args(["apply", "--quiet"])
                    .arg(input)
                    .arg(out)
                    .args(["--translate", "1,0,0"]);
            }
            Cmd::Animate => {
                c.args(["animate", "--quiet"]).arg(input).arg("--out").arg(out);
            }
        }
        c.args(extra);
        c
    }

    fn run(self, input: &Path, out: &Path, extra: &[&str]) -> Output {
        self.command(input, out, extra).output().expect("run vkxform")
    }

    /// Whether `b` is what a successful run writes (xyz32 of 100 points, or an .npy).
    fn is_result(self, b: &[u8]) -> bool {
        match self {
            Cmd::Apply => b.len() == 1200 && b[..4] == 1f32.to_le_bytes(),
            Cmd::Animate => b.starts_with(b"\x93NUMPY") && b.len() > 128,
        }
    }
}

#[track_caller]
fn failed(cmd: Cmd, o: &Output, parts: &[&str]) {
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{cmd:?}: {err}");
    for p in parts {
        assert!(err.contains(p), "{cmd:?}: {p:?} missing in: {err}");
    }
}

#[track_caller]
fn no_temporaries(cmd: Cmd, dir: &Path) {
    let names = listing(dir);
    assert!(
        names.iter().all(|n| !n.starts_with('.')),
        "{cmd:?}: temporary left: {names:?}"
    );
}

#[test]
fn a_link_is_written_through_and_a_read_only_out_needs_force() {
    for cmd in Cmd::BOTH {
        let d = tempfile::tempdir().expect("tempdir");
        let input = cmd.input(d.path());
        let target = d.path().join(format!("t.{}", cmd.ext()));
        fs::write(&target, b"old").expect("write");
        let link = d.path().join(format!("l.{}", cmd.ext()));
        std::os::unix::fs::symlink(target.file_name().unwrap(), &link).expect("symlink");
        let o = cmd.run(&input, &link, &[]);
        assert_eq!(o.status.code(), Some(0), "{cmd:?}: {}", text(&o.stderr));
        assert!(fs::symlink_metadata(&link)
            .expect("lstat")
            .file_type()
            .is_symlink());
        assert!(cmd.is_result(&fs::read(&target).expect("read")), "{cmd:?}");

        fs::write(&target, b"old").expect("write");
        fs::set_permissions(&target, fs::Permissions::from_mode(0o444)).expect("chmod");
        failed(cmd, &cmd.run(&input, &target, &[]), &["read-only", "--force"]);
        failed(
            cmd,
            &cmd.run(&input, &link, &[]),
            &["read-only", "through its link"],
        );
        assert_eq!(fs::read(&target).expect("read"), b"old");
        let o = cmd.run(&input, &target, &["--force"]);
        assert_eq!(o.status.code(), Some(0), "{cmd:?}: {}", text(&o.stderr));
        assert!(cmd.is_result(&fs::read(&target).expect("read")));
        let mode = fs::metadata(&target).expect("stat").permissions().mode() & 0o777;
        assert_eq!(mode, 0o444, "{cmd:?}: the mode is kept");
        no_temporaries(cmd, d.path());
    }
}

#[test]
fn directories_fifos_and_devices_are_refused() {
    for cmd in Cmd::BOTH {
        let d = tempfile::tempdir().expect("tempdir");
        let input = cmd.input(d.path());
        let dir = d.path().join(format!("d.{}", cmd.ext()));
        fs::create_dir(&dir).expect("mkdir");
        failed(cmd, &cmd.run(&input, &dir, &[]), &["directory"]);
        assert_eq!(listing(&dir), Vec::<String>::new());
        let fifo = d.path().join(format!("f.{}", cmd.ext()));
        assert!(Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .is_ok_and(|s| s.success()));
        failed(cmd, &cmd.run(&input, &fifo, &[]), &["FIFO"]);
        let file_type = fs::symlink_metadata(&fifo).expect("lstat").file_type();
        assert!(
            std::os::unix::fs::FileTypeExt::is_fifo(&file_type),
            "{cmd:?}: the FIFO was replaced"
        );
        let dev = d.path().join(format!("null.{}", cmd.ext()));
        std::os::unix::fs::symlink("/dev/null", &dev).expect("symlink");
        failed(cmd, &cmd.run(&input, &dev, &[]), &["device"]);
        // Even with --force.
        failed(cmd, &cmd.run(&input, &dev, &["--force"]), &["device"]);
        assert!(fs::symlink_metadata(&dev)
            .expect("lstat")
            .file_type()
            .is_symlink());
        no_temporaries(cmd, d.path());
    }
}

#[test]
fn out_may_not_be_the_input() {
    for cmd in Cmd::BOTH {
        let d = tempfile::tempdir().expect("tempdir");
        let input = cmd.input(d.path());
        let before = fs::read(&input).expect("read");
        // Animate's OUT is a .glb here, so that the extension is one it writes.
        let o = cmd.run(&input, &input, &[]);
        failed(cmd, &o, &["same file"]);
        let link = d
            .path()
            .join(format!("link.{}", input.extension().unwrap().to_str().unwrap()));
        std::os::unix::fs::symlink(input.file_name().unwrap(), &link).expect("symlink");
        failed(cmd, &cmd.run(&input, &link, &[]), &["same file"]);
        let hard = d
            .path()
            .join(format!("hard.{}", input.extension().unwrap().to_str().unwrap()));
        fs::hard_link(&input, &hard).expect("link");
        failed(cmd, &cmd.run(&input, &hard, &["--force"]), &["same file"]);
        assert_eq!(
            fs::read(&input).expect("read"),
            before,
            "{cmd:?}: the input changed"
        );
        no_temporaries(cmd, d.path());
    }
}

/// Starts `cmd` on a long run into `out` and waits until its temporary file has data.
#[allow(clippy::zombie_processes)]
fn start_long_run(cmd: Cmd, dir: &Path, input: &Path, out: &Path) -> Child {
    let extra: &[&str] = match cmd {
        Cmd::Apply => &["--chunk", "20000"],
        Cmd::Animate => &["--fps", "20000", "--instances", "50", "--loop", "--end", "5"],
    };
    let mut child = cmd
        .command(input, out, extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    let deadline = Instant::now() + Duration::from_secs(90);
    loop {
        let writing = fs::read_dir(dir).expect("read_dir").any(|e| {
            let e = e.expect("entry");
            e.file_name().to_string_lossy().ends_with(".pointio-tmp")
                && e.metadata().is_ok_and(|m| m.len() > 0)
        });
        if writing {
            return child;
        }
        if Instant::now() > deadline || child.try_wait().ok().flatten().is_some() {
            let _ = child.kill();
            let o = child.wait_with_output().expect("wait");
            panic!(
                "{cmd:?}: the run never wrote its temporary file: {}",
                text(&o.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}

#[test]
fn signals_leave_out_untouched_and_no_temporary() {
    for cmd in Cmd::BOTH {
        let d = tempfile::tempdir().expect("tempdir");
        let input = match cmd {
            Cmd::Apply => {
                let p = d.path().join("big.xyz32");
                let pts: Vec<u8> = (0..18_000_000u32)
                    .flat_map(|i| (i as f32).to_le_bytes())
                    .collect();
                fs::write(&p, pts).expect("write");
                p
            }
            Cmd::Animate => cmd.input(d.path()),
        };
        let out = d.path().join(format!("o.{}", cmd.ext()));
        for (signal, code) in [("-INT", 130), ("-TERM", 143)] {
            fs::write(&out, b"precious").expect("write");
            let child = start_long_run(cmd, d.path(), &input, &out);
            let killed = Command::new("kill")
                .arg(signal)
                .arg(child.id().to_string())
                .status();
            assert!(killed.is_ok_and(|s| s.success()));
            let o = child.wait_with_output().expect("wait");
            let err = text(&o.stderr);
            assert_eq!(o.status.code(), Some(code), "{cmd:?} {signal}: {err}");
            assert!(err.contains("interrupted") && err.contains(&signal[1..]), "{err}");
            assert_eq!(fs::read(&out).expect("read"), b"precious", "{cmd:?} {signal}");
            no_temporaries(cmd, d.path());
        }
    }
}
