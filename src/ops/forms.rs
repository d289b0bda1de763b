//! The public forms of every operation, generated from one declaration per operation.
//!
//! An operation declares its kernel, a `launch` function (the host-side validation and
//! parameters shared by every form), its streamed arguments with the kernel binding each one is
//! bound to, and its output binding. [`forms!`] then writes, from that one declaration:
//!
//! - `op(args) -> Result<Vec<Out>>`: host slices in, a new `Vec` out;
//! - `op_into(args, out)`: into the caller's slice, which is unchanged if the call fails;
//! - `op_in_place(args)`: where one argument has the output's type, in place of it (unchanged
//!   if the call fails);
//! - `op_buf(args, dst)`: every stream a [`GpuBuffer`] of the same `Gpu`.
//!
//! Lengths are checked the same way by every form, and an item the device rejects is named
//! by the argument bound where the kernel's check looks, so every form reports the same error.

use crate::context::Gpu;
use crate::error::{check_len, Error, Result};
use crate::exec::call::{Call, Dst, Input, Launch, Output, Src};
use crate::exec::spec::{KernelSpec, Role};
use crate::resident::GpuBuffer;

/// One operation and its generated forms, for listing and for tests that walk them all.
#[derive(Debug)]
pub struct Operation {
    /// The plain form's name, e.g. `"transform_points"`.
    pub name: &'static str,
    /// Every public form of the operation, e.g. `["transform_points", "transform_points_into",
    /// "transform_points_in_place", "transform_points_buf"]`.
    pub forms: &'static [&'static str],
    /// The streamed arguments, `(name, element type)`, in signature order.
    pub streams: &'static [(&'static str, &'static str)],
    /// The output's element type.
    pub output: &'static str,
    pub(crate) kernel: &'static KernelSpec,
}

/// Fails unless every other argument has as many elements as `lens[primary]`; returns that
/// count. Errors name the other argument, as [`check_len`] does.
pub(crate) fn same_lengths(primary: usize, lens: &[(&'static str, usize)]) -> Result<usize> {
    let (pname, n) = lens[primary];
    for (k, (name, len)) in lens.iter().enumerate() {
        if k != primary {
            check_len(name, *len, pname, n)?;
        }
    }
    Ok(n)
}

/// Fails unless every buffer belongs to `gpu`.
pub(crate) fn check_owner(gpu: &Gpu, buffers: &[(&'static str, &Gpu)]) -> Result<()> {
    for (name, g) in buffers {
        if !std::ptr::eq(*g, gpu) {
            return Err(Error::invalid(*name, None, "buffer belongs to another Gpu"));
        }
    }
    Ok(())
}

/// A host slice as the input at `binding`.
pub(crate) fn host_input<'a, T: bytemuck::Pod>(name: &'static str, binding: u32, data: &'a [T]) -> Input<'a> {
    Input {
        name,
        binding,
        stride: std::mem::size_of::<T>(),
        data: Src::Host(bytemuck::cast_slice(data)),
    }
}

/// Three host columns as the inputs `xs`, `ys`, `zs` of a structure-of-arrays kernel.
pub(crate) fn soa_inputs<'a>(kernel: &KernelSpec, [xs, ys, zs]: [&'a [f32]; 3]) -> Vec<Input<'a>> {
    vec![
        host_input("xs", kernel.binding("xs"), xs),
        host_input("ys", kernel.binding("ys"), ys),
        host_input("zs", kernel.binding("zs"), zs),
    ]
}

/// A device buffer as the input at `binding`.
pub(crate) fn buffer_input<'a, T: bytemuck::Pod>(
    name: &'static str,
    binding: u32,
    b: &'a GpuBuffer<'_, T>,
) -> Input<'a> {
    Input {
        name,
        binding,
        stride: std::mem::size_of::<T>(),
        data: Src::Resident(b.resident()),
    }
}

/// A host slice as the output at `binding`.
pub(crate) fn host_output<T: bytemuck::Pod>(binding: u32, data: &mut [T]) -> Output<'_> {
    Output {
        binding,
        stride: std::mem::size_of::<T>(),
        data: Dst::Host(bytemuck::cast_slice_mut(data)),
    }
}

/// A device buffer as the output at `binding` (taken `&mut` by the public forms).
pub(crate) fn buffer_output<'a, T: bytemuck::Pod>(binding: u32, b: &'a GpuBuffer<'_, T>) -> Output<'a> {
    Output {
        binding,
        stride: std::mem::size_of::<T>(),
        data: Dst::Resident(b.resident()),
    }
}

/// How a call runs under [`crate::CpuBelow`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum CpuPath {
    /// On the CPU reference.
    Cpu,
    /// On the CPU reference, timed to measure the operation's crossover.
    Measure,
}

/// The smallest call that measures a crossover (smaller ones run on the CPU meanwhile), and
/// the largest (larger ones run on the device meanwhile).
const MEASURE_ITEMS: std::ops::RangeInclusive<usize> = 256..=100_000;

impl Gpu {
    /// Whether a call of `n` items of `op` runs on the CPU reference, under the options.
    pub(crate) fn cpu_path(&self, op: &'static str, n: usize) -> Option<CpuPath> {
        match self.options().cpu_below {
            crate::CpuBelow::Off => None,
            crate::CpuBelow::Items(k) => (n < k).then_some(CpuPath::Cpu),
            crate::CpuBelow::Auto => match self.cpu_crossover(op) {
                Some(k) => (n < k).then_some(CpuPath::Cpu),
                None if n < *MEASURE_ITEMS.start() => Some(CpuPath::Cpu),
                None if MEASURE_ITEMS.contains(&n) => Some(CpuPath::Measure),
                None => None,
            },
        }
    }

    /// Runs `reference` for a call of `n` items of `op`; when measuring, records the count
    /// the reference processes in one device round trip as the operation's crossover.
    pub(crate) fn on_cpu<T>(
        &self,
        op: &'static str,
        n: usize,
        path: CpuPath,
        reference: impl FnOnce() -> Result<T>,
    ) -> Result<T> {
        let start = std::time::Instant::now();
        let out = reference()?;
        if path == CpuPath::Measure {
            let per_item = start.elapsed().as_secs_f64() / n.max(1) as f64;
            let floor = self.floor_seconds()?;
            let items = (floor / per_item.max(1e-12)).min(1e9) as usize;
            self.set_cpu_crossover(op, items.max(1));
        }
        Ok(out)
    }

    /// Runs `kernel` with `launch` over `items` items.
    pub(crate) fn run_form<'a>(
        &self,
        kernel: &'static KernelSpec,
        launch: &'a Launch<'a>,
        items: usize,
        inputs: Vec<Input<'a>>,
        output: Output<'a>,
        atomic: bool,
    ) -> Result<()> {
        self.run_form_outputs(kernel, launch, items, inputs, vec![output], atomic)
    }

    /// [`Gpu::run_form`] with several outputs.
    pub(crate) fn run_form_outputs<'a>(
        &self,
        kernel: &'static KernelSpec,
        launch: &'a Launch<'a>,
        items: usize,
        inputs: Vec<Input<'a>>,
        outputs: Vec<Output<'a>>,
        atomic: bool,
    ) -> Result<()> {
        // The strides come from the Rust types of the signature; the kernel's table says what
        // its shader reads.
        debug_assert!(inputs
            .iter()
            .map(|i| (i.binding, i.stride, Role::Input))
            .chain(outputs.iter().map(|o| (o.binding, o.stride, Role::Output)))
            .all(|(b, stride, role)| kernel
                .binding_spec(b)
                .is_some_and(|spec| spec.role == role && (spec.stride == 0 || spec.stride == stride))));
        debug_assert!(
            launch.params.bytes().len() <= kernel.params,
            "`{}`: parameters",
            kernel.name
        );
        self.execute(
            Call {
                kernel,
                modes: launch.modes,
                params: launch.params,
                items,
                inputs,
                outputs,
                constants: launch.constants.clone(),
                per_chunk: launch.per_chunk.as_deref(),
                unit: launch.unit,
            },
            atomic,
        )
    }
}

/// Writes the public forms of one operation (see the module doc) and its [`Operation`] entry.
///
/// Arms: `inout` (an argument of the output's type: all four forms), `map` (streams in, a new
/// type out: no in-place form), `generate` (no streamed input; the launch gives the count) and
/// `soa` (three `f32` columns in and three out: all four forms).
macro_rules! forms {
    // The length check: an explicit one, or every stream against the primary one.
    (@lengths $launch:ident, $primary:expr, [$($name:expr => $len:expr),*]) => {
        $crate::ops::forms::same_lengths($primary, &[$(($name, $len)),*])
    };
    (@lengths $launch:ident, $primary:expr, [$($name:expr => $len:expr),*] $check:path) => {
        $check(&$launch, &[$(($name, $len)),*])
    };
    // Under `CpuBelow`, a small call returns the CPU reference's result (nothing without one).
    (@cpu $s:expr, $n:ident, $name:expr, [], $args:tt) => {};
    (@cpu $s:expr, $n:ident, $name:expr, [$cpu:path], ($($a:expr),* $(,)?)) => {
        if let Some(path) = $s.cpu_path($name, $n) {
            return $s.on_cpu($name, $n, path, || $cpu($($a),*));
        }
    };
    (@cpu_into $s:expr, $n:ident, $name:expr, $out:ident, [], $args:tt) => {};
    (@cpu_into $s:expr, $n:ident, $name:expr, $out:ident, [$cpu:path], ($($a:expr),* $(,)?)) => {
        if let Some(path) = $s.cpu_path($name, $n) {
            let v = $s.on_cpu($name, $n, path, || $cpu($($a),*))?;
            $out.copy_from_slice(&v);
            return Ok(());
        }
    };
    (@cpu_soa_into $s:expr, $n:ident, $name:expr, [$ox:ident, $oy:ident, $oz:ident], [], $args:tt) => {};
    (@cpu_soa_into $s:expr, $n:ident, $name:expr, [$ox:ident, $oy:ident, $oz:ident], [$cpu:path], ($($a:expr),* $(,)?)) => {
        if let Some(path) = $s.cpu_path($name, $n) {
            let [x, y, z] = $s.on_cpu($name, $n, path, || $cpu($($a),*))?;
            $ox.copy_from_slice(&x);
            $oy.copy_from_slice(&y);
            $oz.copy_from_slice(&z);
            return Ok(());
        }
    };
    // What a `generate` operation's count is called in length errors.
    (@counted) => { "tracks x times" };
    (@counted $what:literal) => { $what };

    (
        $(#[$doc:meta])*
        inout $info:ident: $plain:ident, $into:ident, $in_place:ident, $buf:ident;
        kernel $k:path, launch $launch:ident ($($u:ident: $ut:ty),*);
        [$($pre:ident: $pt:ty => $pb:literal),*] [$tgt:ident: $tt:ty => $tb:literal] [$($post:ident: $qt:ty => $qb:literal),*]
        -> $ob:literal $(; validate $check:path)? $(; cpu $cpu:path)?
    ) => {
        /// The operation's entry in the registry.
        pub(crate) const $info: $crate::ops::forms::Operation = $crate::ops::forms::Operation {
            name: stringify!($plain),
            forms: &[stringify!($plain), stringify!($into), stringify!($in_place), stringify!($buf)],
            streams: &[$((stringify!($pre), stringify!($pt)),)* (stringify!($tgt), stringify!($tt)) $(, (stringify!($post), stringify!($qt)))*],
            output: stringify!($tt),
            kernel: &$k,
        };

        impl $crate::Gpu {
            $(#[$doc])*
            pub fn $plain(&self, $($u: $ut,)* $($pre: &[$pt],)* $tgt: &[$tt] $(, $post: &[$qt])*) -> $crate::Result<Vec<$tt>> {
                let launch = $launch(self, $($u),*)?;
                let n = $crate::ops::forms::forms!(@lengths launch, 0usize $(+ { let _ = stringify!($pre); 1 })*,
                    [$(stringify!($pre) => $pre.len(),)* stringify!($tgt) => $tgt.len() $(, stringify!($post) => $post.len())*] $($check)?)?;
                $crate::ops::forms::forms!(@cpu self, n, stringify!($plain), [$($cpu)?], ($($u,)* $($pre,)* $tgt $(, $post)*));
                let mut out = $crate::mem::output_vec::<$tt>(n)?;
                let inputs = vec![
                    $($crate::ops::forms::host_input(stringify!($pre), const { $k.binding($pb) }, $pre),)*
                    $crate::ops::forms::host_input(stringify!($tgt), const { $k.binding($tb) }, $tgt)
                    $(, $crate::ops::forms::host_input(stringify!($post), const { $k.binding($qb) }, $post))*
                ];
                let output = $crate::ops::forms::host_output(const { $k.binding($ob) }, &mut out);
                self.run_form(&$k, &launch, n, inputs, output, false)?;
                Ok(out)
            }

            #[doc = concat!("[`Gpu::", stringify!($plain), "`] into `out` (as long as the result). When the input is rejected `out` is unchanged; after a timeout or a lost device it may hold some of the results (see the crate docs).")]
            pub fn $into(&self, $($u: $ut,)* $($pre: &[$pt],)* $tgt: &[$tt], $($post: &[$qt],)* out: &mut [$tt]) -> $crate::Result<()> {
                let launch = $launch(self, $($u),*)?;
                let n = $crate::ops::forms::forms!(@lengths launch, 0usize $(+ { let _ = stringify!($pre); 1 })*,
                    [$(stringify!($pre) => $pre.len(),)* stringify!($tgt) => $tgt.len() $(, stringify!($post) => $post.len())*] $($check)?)?;
                $crate::error::check_len("out", out.len(), stringify!($tgt), n)?;
                $crate::ops::forms::forms!(@cpu_into self, n, stringify!($plain), out, [$($cpu)?], ($($u,)* $($pre,)* $tgt $(, $post)*));
                let inputs = vec![
                    $($crate::ops::forms::host_input(stringify!($pre), const { $k.binding($pb) }, $pre),)*
                    $crate::ops::forms::host_input(stringify!($tgt), const { $k.binding($tb) }, $tgt)
                    $(, $crate::ops::forms::host_input(stringify!($post), const { $k.binding($qb) }, $post))*
                ];
                let output = $crate::ops::forms::host_output(const { $k.binding($ob) }, out);
                self.run_form(&$k, &launch, n, inputs, output, true)
            }

            #[doc = concat!("[`Gpu::", stringify!($plain), "`] in place of `", stringify!($tgt), "`. On error `", stringify!($tgt), "` is unchanged.")]
            pub fn $in_place(&self, $($u: $ut,)* $($pre: &[$pt],)* $tgt: &mut [$tt] $(, $post: &[$qt])*) -> $crate::Result<()> {
                let out = self.$plain($($u,)* $($pre,)* $tgt $(, $post)*)?;
                $tgt.copy_from_slice(&out);
                Ok(())
            }

            #[doc = concat!("[`Gpu::", stringify!($plain), "`] on device buffers of this `Gpu`: `dst` (as long as the result) receives it. When an item is rejected, `dst` may be partly written; the sources never are.")]
            pub fn $buf(&self, $($u: $ut,)* $($pre: &$crate::GpuBuffer<'_, $pt>,)* $tgt: &$crate::GpuBuffer<'_, $tt>, $($post: &$crate::GpuBuffer<'_, $qt>,)* dst: &mut $crate::GpuBuffer<'_, $tt>) -> $crate::Result<()> {
                let launch = $launch(self, $($u),*)?;
                $crate::ops::forms::check_owner(self, &[$((stringify!($pre), $pre.gpu()),)* (stringify!($tgt), $tgt.gpu()), $((stringify!($post), $post.gpu()),)* ("dst", dst.gpu())])?;
                let n = $crate::ops::forms::forms!(@lengths launch, 0usize $(+ { let _ = stringify!($pre); 1 })*,
                    [$(stringify!($pre) => $pre.len(),)* stringify!($tgt) => $tgt.len() $(, stringify!($post) => $post.len())*] $($check)?)?;
                $crate::error::check_len("dst", dst.len(), stringify!($tgt), n)?;
                let inputs = vec![
                    $($crate::ops::forms::buffer_input(stringify!($pre), const { $k.binding($pb) }, $pre),)*
                    $crate::ops::forms::buffer_input(stringify!($tgt), const { $k.binding($tb) }, $tgt)
                    $(, $crate::ops::forms::buffer_input(stringify!($post), const { $k.binding($qb) }, $post))*
                ];
                let output = $crate::ops::forms::buffer_output(const { $k.binding($ob) }, dst);
                self.run_form(&$k, &launch, n, inputs, output, false)
            }
        }
    };

    (
        $(#[$doc:meta])*
        map $info:ident: $plain:ident, $into:ident, $buf:ident;
        kernel $k:path, launch $launch:ident ($($u:ident: $ut:ty),*);
        [$first:ident: $ft:ty => $fb:literal $(, $s:ident: $st:ty => $sb:literal)*] ($($v:ident: $vt:ty),*)
        -> $ot:ty => $ob:literal $(; validate $check:path)? $(; cpu $cpu:path)?
    ) => {
        /// The operation's entry in the registry.
        pub(crate) const $info: $crate::ops::forms::Operation = $crate::ops::forms::Operation {
            name: stringify!($plain),
            forms: &[stringify!($plain), stringify!($into), stringify!($buf)],
            streams: &[(stringify!($first), stringify!($ft)) $(, (stringify!($s), stringify!($st)))*],
            output: stringify!($ot),
            kernel: &$k,
        };

        impl $crate::Gpu {
            $(#[$doc])*
            pub fn $plain(&self, $($u: $ut,)* $first: &[$ft], $($s: &[$st],)* $($v: $vt),*) -> $crate::Result<Vec<$ot>> {
                let launch = $launch(self, $($u,)* $($v),*)?;
                let n = $crate::ops::forms::forms!(@lengths launch, 0, [stringify!($first) => $first.len() $(, stringify!($s) => $s.len())*] $($check)?)?;
                $crate::ops::forms::forms!(@cpu self, n, stringify!($plain), [$($cpu)?], ($($u,)* $first, $($s,)* $($v),*));
                let mut out = $crate::mem::output_vec::<$ot>(n)?;
                let inputs = vec![
                    $crate::ops::forms::host_input(stringify!($first), const { $k.binding($fb) }, $first)
                    $(, $crate::ops::forms::host_input(stringify!($s), const { $k.binding($sb) }, $s))*
                ];
                let output = $crate::ops::forms::host_output(const { $k.binding($ob) }, &mut out);
                self.run_form(&$k, &launch, n, inputs, output, false)?;
                Ok(out)
            }

            #[doc = concat!("[`Gpu::", stringify!($plain), "`] into `out` (as long as the result). When the input is rejected `out` is unchanged; after a timeout or a lost device it may hold some of the results (see the crate docs).")]
            pub fn $into(&self, $($u: $ut,)* $first: &[$ft], $($s: &[$st],)* $($v: $vt,)* out: &mut [$ot]) -> $crate::Result<()> {
                let launch = $launch(self, $($u,)* $($v),*)?;
                let n = $crate::ops::forms::forms!(@lengths launch, 0, [stringify!($first) => $first.len() $(, stringify!($s) => $s.len())*] $($check)?)?;
                $crate::error::check_len("out", out.len(), stringify!($first), n)?;
                $crate::ops::forms::forms!(@cpu_into self, n, stringify!($plain), out, [$($cpu)?], ($($u,)* $first, $($s,)* $($v),*));
                let inputs = vec![
                    $crate::ops::forms::host_input(stringify!($first), const { $k.binding($fb) }, $first)
                    $(, $crate::ops::forms::host_input(stringify!($s), const { $k.binding($sb) }, $s))*
                ];
                let output = $crate::ops::forms::host_output(const { $k.binding($ob) }, out);
                self.run_form(&$k, &launch, n, inputs, output, true)
            }

            #[doc = concat!("[`Gpu::", stringify!($plain), "`] on device buffers of this `Gpu`: `dst` (as long as the result) receives it. When an item is rejected, `dst` may be partly written; the sources never are.")]
            pub fn $buf(&self, $($u: $ut,)* $first: &$crate::GpuBuffer<'_, $ft>, $($s: &$crate::GpuBuffer<'_, $st>,)* $($v: $vt,)* dst: &mut $crate::GpuBuffer<'_, $ot>) -> $crate::Result<()> {
                let launch = $launch(self, $($u,)* $($v),*)?;
                $crate::ops::forms::check_owner(self, &[(stringify!($first), $first.gpu()), $((stringify!($s), $s.gpu()),)* ("dst", dst.gpu())])?;
                let n = $crate::ops::forms::forms!(@lengths launch, 0, [stringify!($first) => $first.len() $(, stringify!($s) => $s.len())*] $($check)?)?;
                $crate::error::check_len("dst", dst.len(), stringify!($first), n)?;
                let inputs = vec![
                    $crate::ops::forms::buffer_input(stringify!($first), const { $k.binding($fb) }, $first)
                    $(, $crate::ops::forms::buffer_input(stringify!($s), const { $k.binding($sb) }, $s))*
                ];
                let output = $crate::ops::forms::buffer_output(const { $k.binding($ob) }, dst);
                self.run_form(&$k, &launch, n, inputs, output, false)
            }
        }
    };

    (
        $(#[$doc:meta])*
        generate $info:ident: $plain:ident, $into:ident, $buf:ident;
        kernel $k:path, launch $launch:ident ($($u:ident: $ut:ty),*);
        -> $ot:ty => $ob:literal $(, counted as $what:literal)? $(; cpu $cpu:path)?
    ) => {
        /// The operation's entry in the registry.
        pub(crate) const $info: $crate::ops::forms::Operation = $crate::ops::forms::Operation {
            name: stringify!($plain),
            forms: &[stringify!($plain), stringify!($into), stringify!($buf)],
            streams: &[],
            output: stringify!($ot),
            kernel: &$k,
        };

        impl $crate::Gpu {
            $(#[$doc])*
            pub fn $plain(&self, $($u: $ut),*) -> $crate::Result<Vec<$ot>> {
                let launch = $launch(self, $($u),*)?;
                let n = launch.items.unwrap_or(0);
                $crate::ops::forms::forms!(@cpu self, n, stringify!($plain), [$($cpu)?], ($($u),*));
                let mut out = $crate::mem::output_vec::<$ot>(n)?;
                let output = $crate::ops::forms::host_output(const { $k.binding($ob) }, &mut out);
                self.run_form(&$k, &launch, n, Vec::new(), output, false)?;
                Ok(out)
            }

            #[doc = concat!("[`Gpu::", stringify!($plain), "`] into `out` (as long as the result). When the input is rejected `out` is unchanged; after a timeout or a lost device it may hold some of the results (see the crate docs).")]
            pub fn $into(&self, $($u: $ut,)* out: &mut [$ot]) -> $crate::Result<()> {
                let launch = $launch(self, $($u),*)?;
                let n = launch.items.unwrap_or(0);
                $crate::error::check_len("out", out.len(), $crate::ops::forms::forms!(@counted $($what)?), n)?;
                $crate::ops::forms::forms!(@cpu_into self, n, stringify!($plain), out, [$($cpu)?], ($($u),*));
                let output = $crate::ops::forms::host_output(const { $k.binding($ob) }, out);
                self.run_form(&$k, &launch, n, Vec::new(), output, true)
            }

            #[doc = concat!("[`Gpu::", stringify!($plain), "`] into a device buffer `dst` of this `Gpu` (as long as the result).")]
            pub fn $buf(&self, $($u: $ut,)* dst: &mut $crate::GpuBuffer<'_, $ot>) -> $crate::Result<()> {
                let launch = $launch(self, $($u),*)?;
                let n = launch.items.unwrap_or(0);
                $crate::error::check_len("dst", dst.len(), $crate::ops::forms::forms!(@counted $($what)?), n)?;
                $crate::ops::forms::check_owner(self, &[("dst", dst.gpu())])?;
                let output = $crate::ops::forms::buffer_output(const { $k.binding($ob) }, dst);
                self.run_form(&$k, &launch, n, Vec::new(), output, false)
            }
        }
    };

    (
        $(#[$doc:meta])*
        soa $info:ident: $plain:ident, $into:ident, $in_place:ident, $buf:ident;
        kernel $k:path, launch $launch:ident ($($u:ident: $ut:ty),*);
        [$x:literal, $y:literal, $z:literal] -> [$ox:literal, $oy:literal, $oz:literal] $(; cpu $cpu:path)?
    ) => {
        /// The operation's entry in the registry.
        pub(crate) const $info: $crate::ops::forms::Operation = $crate::ops::forms::Operation {
            name: stringify!($plain),
            forms: &[stringify!($plain), stringify!($into), stringify!($in_place), stringify!($buf)],
            streams: &[("xs", "f32"), ("ys", "f32"), ("zs", "f32")],
            output: "[Vec<f32>; 3]",
            kernel: &$k,
        };

        impl $crate::Gpu {
            $(#[$doc])*
            pub fn $plain(&self, $($u: $ut,)* xs: &[f32], ys: &[f32], zs: &[f32]) -> $crate::Result<[Vec<f32>; 3]> {
                let launch = $launch(self, $($u),*)?;
                let n = $crate::ops::forms::same_lengths(0, &[("xs", xs.len()), ("ys", ys.len()), ("zs", zs.len())])?;
                $crate::ops::forms::forms!(@cpu self, n, stringify!($plain), [$($cpu)?], ($($u,)* xs, ys, zs));
                let mut out = [
                    $crate::mem::output_vec::<f32>(n)?,
                    $crate::mem::output_vec::<f32>(n)?,
                    $crate::mem::output_vec::<f32>(n)?,
                ];
                let [ox, oy, oz] = &mut out;
                self.run_form_outputs(&$k, &launch, n, $crate::ops::forms::soa_inputs(&$k, [xs, ys, zs]), vec![
                    $crate::ops::forms::host_output(const { $k.binding($ox) }, ox),
                    $crate::ops::forms::host_output(const { $k.binding($oy) }, oy),
                    $crate::ops::forms::host_output(const { $k.binding($oz) }, oz),
                ], false)?;
                Ok(out)
            }

            #[doc = concat!("[`Gpu::", stringify!($plain), "`] into `out_xs`, `out_ys` and `out_zs` (as long as the inputs). When the input is rejected they are unchanged; after a timeout or a lost device they may hold some of the results (see the crate docs).")]
            #[allow(clippy::too_many_arguments)]
            pub fn $into(&self, $($u: $ut,)* xs: &[f32], ys: &[f32], zs: &[f32], out_xs: &mut [f32], out_ys: &mut [f32], out_zs: &mut [f32]) -> $crate::Result<()> {
                let launch = $launch(self, $($u),*)?;
                let n = $crate::ops::forms::same_lengths(0, &[("xs", xs.len()), ("ys", ys.len()), ("zs", zs.len())])?;
                for (name, len) in [("out_xs", out_xs.len()), ("out_ys", out_ys.len()), ("out_zs", out_zs.len())] {
                    $crate::error::check_len(name, len, "xs", n)?;
                }
                $crate::ops::forms::forms!(@cpu_soa_into self, n, stringify!($plain), [out_xs, out_ys, out_zs], [$($cpu)?], ($($u,)* xs, ys, zs));
                self.run_form_outputs(&$k, &launch, n, $crate::ops::forms::soa_inputs(&$k, [xs, ys, zs]), vec![
                    $crate::ops::forms::host_output(const { $k.binding($ox) }, out_xs),
                    $crate::ops::forms::host_output(const { $k.binding($oy) }, out_ys),
                    $crate::ops::forms::host_output(const { $k.binding($oz) }, out_zs),
                ], true)
            }

            #[doc = concat!("[`Gpu::", stringify!($plain), "`] in place of `xs`, `ys` and `zs`. On error they are unchanged.")]
            pub fn $in_place(&self, $($u: $ut,)* xs: &mut [f32], ys: &mut [f32], zs: &mut [f32]) -> $crate::Result<()> {
                let [x, y, z] = self.$plain($($u,)* xs, ys, zs)?;
                xs.copy_from_slice(&x);
                ys.copy_from_slice(&y);
                zs.copy_from_slice(&z);
                Ok(())
            }

            #[doc = concat!("[`Gpu::", stringify!($plain), "`] on device buffers of this `Gpu`: `dst_xs`, `dst_ys` and `dst_zs` (as long as the inputs) receive the result.")]
            #[allow(clippy::too_many_arguments)]
            pub fn $buf(&self, $($u: $ut,)* xs: &$crate::GpuBuffer<'_, f32>, ys: &$crate::GpuBuffer<'_, f32>, zs: &$crate::GpuBuffer<'_, f32>, dst_xs: &mut $crate::GpuBuffer<'_, f32>, dst_ys: &mut $crate::GpuBuffer<'_, f32>, dst_zs: &mut $crate::GpuBuffer<'_, f32>) -> $crate::Result<()> {
                let launch = $launch(self, $($u),*)?;
                $crate::ops::forms::check_owner(self, &[("xs", xs.gpu()), ("ys", ys.gpu()), ("zs", zs.gpu()), ("dst_xs", dst_xs.gpu()), ("dst_ys", dst_ys.gpu()), ("dst_zs", dst_zs.gpu())])?;
                let n = $crate::ops::forms::same_lengths(0, &[("xs", xs.len()), ("ys", ys.len()), ("zs", zs.len())])?;
                for (name, len) in [("dst_xs", dst_xs.len()), ("dst_ys", dst_ys.len()), ("dst_zs", dst_zs.len())] {
                    $crate::error::check_len(name, len, "xs", n)?;
                }
                let inputs = vec![
                    $crate::ops::forms::buffer_input("xs", const { $k.binding($x) }, xs),
                    $crate::ops::forms::buffer_input("ys", const { $k.binding($y) }, ys),
                    $crate::ops::forms::buffer_input("zs", const { $k.binding($z) }, zs),
                ];
                self.run_form_outputs(&$k, &launch, n, inputs, vec![
                    $crate::ops::forms::buffer_output(const { $k.binding($ox) }, dst_xs),
                    $crate::ops::forms::buffer_output(const { $k.binding($oy) }, dst_ys),
                    $crate::ops::forms::buffer_output(const { $k.binding($oz) }, dst_zs),
                ], false)
            }
        }
    };
}
pub(crate) use forms;
