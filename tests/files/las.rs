//! LAS files built by hand for the tests: any version 1.0-1.4 and point format 0-10, with
//! extra bytes, a GeoTIFF CRS VLR, an EVLR (1.4), bytes between the VLRs and the points,
//! and point records whose every byte but X, Y, Z is pseudo-random (so that a lost or moved
//! bit shows). The header's bounding box is the points' own, so that an identity rewrite is
//! the same bytes.

use std::path::PathBuf;

/// Bytes of each point format's own fields (LAS 1.4 R15, tables 7-17).
pub const BASE_LEN: [u16; 11] = [20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67];

/// Where the header fields are.
pub const AT_POINT_DATA: usize = 96;
pub const AT_FORMAT: usize = 104;
pub const AT_RECORD_LENGTH: usize = 105;
pub const AT_COUNT: usize = 107;
pub const AT_SCALE: usize = 131;
pub const AT_OFFSET: usize = 155;
pub const AT_BOUNDS: usize = 179;

/// What [`build`] makes.
#[derive(Debug, Clone)]
pub struct Spec {
    /// Minor version, 0 to 4.
    pub minor: u8,
    /// Point format, 0 to 10.
    pub format: u8,
    pub extra_bytes: u16,
    pub points: usize,
    pub scale: [f64; 3],
    pub offset: [f64; 3],
    /// A GeoTIFF key directory VLR.
    pub crs: bool,
    /// A COPC info VLR (and, for 1.4, a COPC hierarchy EVLR).
    pub copc: bool,
    /// An EVLR (1.4 only).
    pub evlr: bool,
    /// Bytes between the last VLR and the point data.
    pub gap: usize,
    pub seed: u64,
}

impl Default for Spec {
    fn default() -> Self {
        Spec {
            minor: 2,
            format: 3,
            extra_bytes: 0,
            points: 9,
            scale: [0.01, 0.01, 0.001],
            offset: [637_000.0, 850_000.0, 0.0],
            crs: false,
            copc: false,
            evlr: false,
            gap: 0,
            seed: 1,
        }
    }
}

/// A small deterministic generator (splitmix64).
pub struct Bits(u64);

impl Bits {
    pub fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
}

fn vlr(user: &str, id: u16, data: &[u8]) -> Vec<u8> {
    let mut b = vec![0u8; 54];
    b[2..2 + user.len()].copy_from_slice(user.as_bytes());
    b[18..20].copy_from_slice(&id.to_le_bytes());
    b[20..22].copy_from_slice(&(data.len() as u16).to_le_bytes());
    b[22..31].copy_from_slice(b"test data");
    b.extend_from_slice(data);
    b
}

fn evlr(user: &str, id: u16, data: &[u8]) -> Vec<u8> {
    let mut b = vec![0u8; 60];
    b[2..2 + user.len()].copy_from_slice(user.as_bytes());
    b[18..20].copy_from_slice(&id.to_le_bytes());
    b[20..28].copy_from_slice(&(data.len() as u64).to_le_bytes());
    b[28..39].copy_from_slice(b"test record");
    b.extend_from_slice(data);
    b
}

fn put(b: &mut [u8], at: usize, v: &[u8]) {
    b[at..at + v.len()].copy_from_slice(v);
}

/// The stored X, Y, Z of point `i`: a small survey tile around the offset.
pub fn xyz_of(i: usize, r: &mut Bits) -> [i32; 3] {
    let j = i as i64;
    [
        (j * 997 % 50_000 - 25_000) as i32 + (r.next() % 7) as i32,
        (j * 7919 % 40_000 - 20_000) as i32,
        (j * 31 % 9_000) as i32 - 100,
    ]
}

/// A LAS file as `spec` says.
pub fn build(spec: &Spec) -> Vec<u8> {
    let header_size: u16 = [227, 227, 227, 235, 375][usize::from(spec.minor)];
    let rl = BASE_LEN[usize::from(spec.format)] + spec.extra_bytes;
    let mut vlrs = Vec::new();
    let mut count = 0u32;
    if spec.copc {
        vlrs.extend(vlr("copc", 1, &[0u8; 160]));
        count += 1;
    }
    if spec.crs {
        // GeoKeyDirectory: version 1.1.0, one key: ProjectedCSTypeGeoKey = 32610.
        let keys: [u16; 8] = [1, 1, 0, 1, 3072, 0, 1, 32610];
        let data: Vec<u8> = keys.iter().flat_map(|k| k.to_le_bytes()).collect();
        vlrs.extend(vlr("LASF_Projection", 34735, &data));
        count += 1;
    }
    if spec.extra_bytes > 0 {
        // One extra bytes descriptor of type 0 (undocumented bytes) covering them all.
        let mut d = vec![0u8; 192];
        d[2] = 0;
        d[3] = spec.extra_bytes.min(255) as u8;
        d[4..9].copy_from_slice(b"extra");
        vlrs.extend(vlr("LASF_Spec", 4, &d));
        count += 1;
    }
    let data_offset = usize::from(header_size) + vlrs.len() + spec.gap;
    let mut b = vec![0u8; usize::from(header_size)];
    b[..4].copy_from_slice(b"LASF");
    put(&mut b, 4, &7u16.to_le_bytes());
    put(
        &mut b,
        6,
        &(if spec.minor >= 4 { 16u16 } else { 0 }).to_le_bytes(),
    );
    put(&mut b, 8, b"0123456789abcdef");
    b[24] = 1;
    b[25] = spec.minor;
    put(&mut b, 26, b"vkxform test");
    put(&mut b, 58, b"tests/files/las.rs");
    put(&mut b, 90, &100u16.to_le_bytes());
    put(&mut b, 92, &2026u16.to_le_bytes());
    put(&mut b, 94, &header_size.to_le_bytes());
    put(&mut b, AT_POINT_DATA, &(data_offset as u32).to_le_bytes());
    put(&mut b, 100, &count.to_le_bytes());
    b[AT_FORMAT] = spec.format;
    put(&mut b, AT_RECORD_LENGTH, &rl.to_le_bytes());
    let legacy = if spec.format >= 6 { 0 } else { spec.points as u32 };
    put(&mut b, AT_COUNT, &legacy.to_le_bytes());
    for k in 0..3 {
        put(&mut b, AT_SCALE + 8 * k, &spec.scale[k].to_le_bytes());
        put(&mut b, AT_OFFSET + 8 * k, &spec.offset[k].to_le_bytes());
    }
    if spec.minor >= 4 {
        put(&mut b, 247, &(spec.points as u64).to_le_bytes());
    }
    b.extend_from_slice(&vlrs);
    b.extend(std::iter::repeat_n(0xa5u8, spec.gap));
    assert_eq!(b.len(), data_offset);
    let mut r = Bits(spec.seed);
    let (mut lo, mut hi) = ([i32::MAX; 3], [i32::MIN; 3]);
    let mut returns = [0u64; 15];
    for i in 0..spec.points {
        let xyz = xyz_of(i, &mut r);
        let mut rec: Vec<u8> = xyz.iter().flat_map(|q| q.to_le_bytes()).collect();
        while rec.len() < usize::from(rl) {
            rec.extend_from_slice(&r.next().to_le_bytes());
        }
        rec.truncate(usize::from(rl));
        // A valid return number (1 to 5, or 1 to 15) of at most the number of returns.
        let ret = if spec.format >= 6 {
            let n = 1 + (rec[14] & 0x0f) % 15;
            let k = 1 + (rec[14] >> 4) % n;
            rec[14] = k | (n << 4);
            k
        } else {
            let n = 1 + ((rec[14] >> 3) & 7) % 5;
            let k = 1 + (rec[14] & 7) % n;
            rec[14] = (rec[14] & 0xc0) | k | (n << 3);
            k
        };
        returns[usize::from(ret) - 1] += 1;
        for k in 0..3 {
            lo[k] = lo[k].min(xyz[k]);
            hi[k] = hi[k].max(xyz[k]);
        }
        b.extend_from_slice(&rec);
    }
    for (k, n) in returns.iter().take(5).enumerate() {
        if spec.format < 6 {
            put(&mut b, 111 + 4 * k, &(*n as u32).to_le_bytes());
        }
    }
    if spec.minor >= 4 {
        for (k, n) in returns.iter().enumerate() {
            put(&mut b, 255 + 8 * k, &n.to_le_bytes());
        }
    }
    if spec.points > 0 {
        for k in 0..3 {
            let l = f64::from(lo[k]) * spec.scale[k] + spec.offset[k];
            let h = f64::from(hi[k]) * spec.scale[k] + spec.offset[k];
            put(&mut b, AT_BOUNDS + 16 * k, &h.to_le_bytes());
            put(&mut b, AT_BOUNDS + 16 * k + 8, &l.to_le_bytes());
        }
    }
    if spec.minor >= 4 && (spec.evlr || spec.copc) {
        let start = b.len() as u64;
        let mut n = 0u32;
        if spec.evlr {
            b.extend(evlr("vkxform_test", 7, b"sixteen bytes!!!"));
            n += 1;
        }
        if spec.copc {
            b.extend(evlr("copc", 1000, &[0u8; 32]));
            n += 1;
        }
        put(&mut b, 235, &start.to_le_bytes());
        put(&mut b, 243, &n.to_le_bytes());
    }
    b
}

/// `b` (a file of `files::las::build`) with every point's X, Y, Z from `xyz(i)` and the
/// header's bounding box set to `bounds` (min, max), whatever the points are.
pub fn with_points(mut b: Vec<u8>, xyz: impl Fn(usize) -> [i32; 3], bounds: ([f64; 3], [f64; 3])) -> Vec<u8> {
    let data = u32::from_le_bytes(b[96..100].try_into().unwrap()) as usize;
    let rl = usize::from(u16::from_le_bytes([b[105], b[106]]));
    let n = (b.len() - data) / rl;
    for i in 0..n {
        let r = &mut b[data + i * rl..data + i * rl + 12];
        for (k, q) in xyz(i).iter().enumerate() {
            r[4 * k..4 * k + 4].copy_from_slice(&q.to_le_bytes());
        }
    }
    for k in 0..3 {
        b[AT_BOUNDS + 16 * k..][..8].copy_from_slice(&bounds.1[k].to_le_bytes());
        b[AT_BOUNDS + 16 * k + 8..][..8].copy_from_slice(&bounds.0[k].to_le_bytes());
    }
    b
}

/// The stored X, Y, Z and the rest of each record of an uncompressed LAS file.
pub fn records(b: &[u8]) -> (Vec<[i32; 3]>, Vec<Vec<u8>>) {
    let data = u32::from_le_bytes(b[96..100].try_into().unwrap()) as usize;
    let rl = usize::from(u16::from_le_bytes([b[105], b[106]]));
    let legacy = u32::from_le_bytes(b[107..111].try_into().unwrap()) as usize;
    let n = if legacy == 0 && b[25] >= 4 {
        u64::from_le_bytes(b[247..255].try_into().unwrap()) as usize
    } else {
        legacy
    };
    let mut xyz = Vec::with_capacity(n);
    let mut rest = Vec::with_capacity(n);
    for i in 0..n {
        let r = &b[data + i * rl..data + (i + 1) * rl];
        xyz.push([0, 1, 2].map(|k| i32::from_le_bytes(r[4 * k..4 * k + 4].try_into().unwrap())));
        rest.push(r[12..].to_vec());
    }
    (xyz, rest)
}

/// Scale and offset of a LAS header.
pub fn scale_offset(b: &[u8]) -> ([f64; 3], [f64; 3]) {
    let f = |at: usize| f64::from_le_bytes(b[at..at + 8].try_into().unwrap());
    (
        [0, 1, 2].map(|k| f(AT_SCALE + 8 * k)),
        [0, 1, 2].map(|k| f(AT_OFFSET + 8 * k)),
    )
}

/// Where laspy's test files are (`scripts/testdata.sh` fetches them); panics, naming the
/// script, when they are missing.
pub fn real_files() -> Vec<PathBuf> {
    let dir = match std::env::var_os("VKXFORM_LAS_DATA") {
        Some(d) => PathBuf::from(d),
        None => {
            let cache = std::env::var_os("XDG_CACHE_HOME")
                .map(PathBuf::from)
                .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")))
                .expect("HOME or XDG_CACHE_HOME");
            cache.join("vkxform").join("laspy-2.7.0")
        }
    };
    assert!(
        dir.join(".complete").exists(),
        "laspy's LAS/LAZ test files are missing from {}: run scripts/testdata.sh (make test \
         does) to fetch them from PyPI",
        dir.display()
    );
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("read the test data folder")
        .map(|e| e.expect("entry").path())
        .filter(|p| matches!(p.extension().and_then(|e| e.to_str()), Some("las" | "laz")))
        .collect();
    v.sort();
    assert!(
        v.len() >= 21,
        "expected laspy's 21 LAS/LAZ files in {}, found {}",
        dir.display(),
        v.len()
    );
    v
}
