//! Real LAS, LAZ and COPC files (laspy 2.7.0's test data, fetched by `scripts/testdata.sh`;
//! the tests fail, naming the script, when they are missing) through `vkxform::io`: every
//! file with an identity and with a rigid transform, to LAS and to LAZ, read back by the
//! `las` crate as an independent reader: every byte of every record but X, Y, Z the same, the
//! point count, format and version the same, and x, y, z the f64 transform of the input
//! within half a quantum. The transforms run on the host in f64 (the file side is what is
//! tested; `python/tests/test_las.py` runs the command line and checks with laspy).

mod files;

use glam::{DMat4, DVec3};
use std::convert::Infallible;
use std::path::Path;
use vkxform::io::{self, Coords, FileInfo, ReadOptions, Reader, WriteOptions, Writer};

fn transcode(src: &Path, dst: &Path, m: DMat4) -> FileInfo {
    let mut reader = Reader::open(src, ReadOptions::default()).unwrap();
    reader.plan_affine(&m).unwrap();
    let mut w = Writer::create(dst, WriteOptions::default()).unwrap();
    io::transcode(
        reader,
        &mut w,
        |c| {
            if let Coords::F64(p) = c.positions {
                for q in p.iter_mut() {
                    *q = m.transform_point3(DVec3::from_array(*q)).to_array();
                }
            }
            Ok::<(), Infallible>(())
        },
        |_, _| {},
    )
    .unwrap_or_else(|e| panic!("{}: {e}", src.display()))
}

/// Every point's record, x, y, z, as the `las` crate reads them.
fn read(path: &Path) -> (las::Header, Vec<u8>, Vec<[f64; 3]>) {
    let mut r = las::Reader::from_path(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let pd = r.read_all().unwrap();
    let xyz = pd
        .x()
        .zip(pd.y())
        .zip(pd.z())
        .map(|((x, y), z)| [x, y, z])
        .collect();
    (r.header().clone(), pd.raw_bytes().to_vec(), xyz)
}

fn without_xyz(records: &[u8], rl: usize) -> Vec<u8> {
    let mut v = records.to_vec();
    for r in v.chunks_exact_mut(rl) {
        r[..12].fill(0);
    }
    v
}

#[test]
fn every_real_file_round_trips() {
    let dir = tempfile::tempdir().unwrap();
    let rigid = DMat4::from_translation(DVec3::new(1250.5, -730.25, 12.125))
        * DMat4::from_axis_angle(DVec3::new(0.2, 0.3, 1.0).normalize(), 33f64.to_radians());
    let mut checked = 0;
    for src in files::las::real_files() {
        let name = src.file_stem().unwrap().to_string_lossy().replace(".copc", "");
        let (h_in, rec_in, xyz_in) = read(&src);
        let rl = h_in.point_format().len() as usize;
        for (kind, m) in [("identity", DMat4::IDENTITY), ("rigid", rigid)] {
            for ext in ["las", "laz"] {
                let dst = dir.path().join(format!("{name}-{kind}.{ext}"));
                let info = transcode(&src, &dst, m);
                let (h, rec, xyz) = read(&dst);
                let what = format!("{} -> {kind} -> {ext}", src.display());
                assert_eq!(h.number_of_points(), h_in.number_of_points(), "{what}");
                assert_eq!(h.version(), h_in.version(), "{what}");
                assert_eq!(
                    h.point_format().to_u8().ok(),
                    h_in.point_format().to_u8().ok(),
                    "{what}"
                );
                assert_eq!(
                    h.point_format().extra_bytes,
                    h_in.point_format().extra_bytes,
                    "{what}"
                );
                let (a, b) = (without_xyz(&rec, rl), without_xyz(&rec_in, rl));
                if let Some(i) = (0..a.len().min(b.len())).find(|&i| a[i] != b[i]) {
                    panic!(
                        "{what}: a field other than x, y, z changed: byte {} of record {} ({} vs {})",
                        i % rl,
                        i / rl,
                        a[i],
                        b[i]
                    );
                }
                assert_eq!(a.len(), b.len(), "{what}");
                let s = [
                    h.transforms().x.scale,
                    h.transforms().y.scale,
                    h.transforms().z.scale,
                ];
                let o = [
                    h.transforms().x.offset,
                    h.transforms().y.offset,
                    h.transforms().z.offset,
                ];
                assert_eq!(info.las.as_ref().unwrap().offset, o, "{what}");
                for (p, q) in xyz_in.iter().zip(&xyz) {
                    let want = m.transform_point3(DVec3::from_array(*p)).to_array();
                    for k in 0..3 {
                        let tol = s[k] / 2.0 + 1e-9 * (1.0 + want[k].abs());
                        assert!((q[k] - want[k]).abs() <= tol, "{what}: {} vs {}", q[k], want[k]);
                    }
                }
                if kind == "identity" {
                    assert!(rec == rec_in, "{what}: the identity changed a record");
                }
                checked += 1;
            }
        }
    }
    assert!(checked >= 84, "{checked} round trips");
}

#[test]
fn laz_to_las_to_laz_keeps_the_records() {
    let dir = tempfile::tempdir().unwrap();
    let src = files::las::real_files()
        .into_iter()
        .find(|p| p.ends_with("autzen_trim.laz"))
        .expect("autzen_trim.laz");
    let a = dir.path().join("a.las");
    let b = dir.path().join("b.laz");
    let c = dir.path().join("c.las");
    let info = transcode(&src, &a, DMat4::IDENTITY);
    assert_eq!(info.points, 110_000);
    transcode(&a, &b, DMat4::IDENTITY);
    transcode(&b, &c, DMat4::IDENTITY);
    assert!(std::fs::read(&a).unwrap() == std::fs::read(&c).unwrap());
    assert!(std::fs::metadata(&b).unwrap().len() < std::fs::metadata(&a).unwrap().len() / 3);
}
