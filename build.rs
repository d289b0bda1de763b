//! Compiles every `shaders/ops/*.comp` (kernels; `#include`s come from `shaders/lib/`) to SPIR-V
//! with glslang, into `OUT_DIR`, once per shader shape and access path:
//!
//! - shape, by preprocessor define: `VARIANT_WIDE` (several items per invocation, wide vec4
//!   accesses, for CPU devices) or `VARIANT_LANE` (one item per invocation, for GPUs);
//! - access path: storage buffers bound through descriptors (`NAME.SHAPE.spv`), or reached
//!   through buffer device addresses pushed with the constants (`NAME.SHAPE.bda.spv`, defines
//!   `ACCESS_BDA`, Vulkan 1.2).
//!
//! Shaders declare their storage buffers with one line each,
//! `#pragma vkxform buffer BINDING [QUALIFIERS] TYPE NAME`, which this script expands for the
//! access path: a descriptor binding with an array `NAME[]`, or a buffer reference type and a
//! macro `NAME` that reads the binding's address from the push constants (`pc.addr[BINDING]`).
//! `VKX_ADDRESSES` (the highest binding plus one, rounded up to even so that the parameters
//! after the addresses stay 16-byte aligned) sizes the address array.
//!
//! A GLSL error fails the build and names the file and line.

use glslang::include::{IncludeHandler, IncludeResult, IncludeType};
use glslang::{
    Compiler, CompilerOptions, ShaderInput, ShaderSource, ShaderStage, SourceLanguage, SpirvVersion, Target,
    VulkanVersion,
};
use std::fs;
use std::path::{Path, PathBuf};

/// Shape name and the define that selects it.
const SHAPES: [(&str, &str); 2] = [("wide", "VARIANT_WIDE"), ("lane", "VARIANT_LANE")];

/// One `#pragma vkxform buffer` line.
struct Buffer {
    binding: u32,
    qualifiers: String,
    ty: String,
    name: String,
}

fn parse_buffer(line: &str) -> Option<Result<Buffer, String>> {
    let rest = line.trim().strip_prefix("#pragma vkxform buffer")?;
    let words: Vec<&str> = rest.split_whitespace().collect();
    if words.len() < 3 {
        return Some(Err(format!(
            "`{}`: expected BINDING [QUALIFIERS] TYPE NAME",
            line.trim()
        )));
    }
    let Ok(binding) = words[0].parse() else {
        return Some(Err(format!("`{}`: the binding is not a number", line.trim())));
    };
    let n = words.len();
    Some(Ok(Buffer {
        binding,
        qualifiers: words[1..n - 2].join(" "),
        ty: words[n - 2].to_string(),
        name: words[n - 1].to_string(),
    }))
}

/// The GLSL for one buffer line on one access path.
fn expand(b: &Buffer, bda: bool) -> String {
    if !bda {
        return format!(
            "layout(std430, set = 0, binding = {}) {} buffer VkxBuffer_{} {{ {} {}[]; }};",
            b.binding, b.qualifiers, b.name, b.ty, b.name
        );
    }
    let align = match b.ty.as_str() {
        "vec4" | "mat4" | "uvec4" | "ivec4" => 16,
        "vec2" | "uvec2" | "ivec2" => 8,
        _ => 4,
    };
    format!(
        "layout(buffer_reference, std430, buffer_reference_align = {align}) {} buffer VkxRef_{} {{ {} v[]; }};\n#define {} (VkxRef_{}(pc.addr[{}]).v)",
        b.qualifiers, b.name, b.ty, b.name, b.name, b.binding
    )
}

/// `text` with every buffer line expanded; also the highest binding seen.
fn expand_all(text: &str, bda: bool) -> Result<(String, u32), String> {
    let mut out = String::with_capacity(text.len() + 512);
    let mut max = 0;
    for line in text.lines() {
        match parse_buffer(line) {
            Some(b) => {
                let b = b?;
                max = max.max(b.binding);
                out.push_str(&expand(&b, bda));
            }
            None => out.push_str(line),
        }
        out.push('\n');
    }
    Ok((out, max))
}

struct ShaderDirIncludes {
    dir: PathBuf,
    bda: bool,
}

impl IncludeHandler for ShaderDirIncludes {
    fn include(
        &mut self,
        _ty: IncludeType,
        header_name: &str,
        _includer_name: &str,
        _include_depth: usize,
    ) -> Option<IncludeResult> {
        let path = self.dir.join(header_name);
        let data = fs::read_to_string(&path).ok()?;
        let (data, _) = expand_all(&data, self.bda).ok()?;
        Some(IncludeResult {
            name: header_name.to_string(),
            data,
        })
    }
}

fn compile(compiler: &Compiler, lib: &Path, path: &Path, shape: &str, bda: bool) -> Result<Vec<u32>, String> {
    let raw = fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let (text, max_binding) = expand_all(&raw, bda).map_err(|e| format!("{}: {e}", path.display()))?;
    let source = ShaderSource::from(text);
    let target = if bda {
        Target::Vulkan {
            version: VulkanVersion::Vulkan1_2,
            spirv_version: SpirvVersion::SPIRV1_5,
        }
    } else {
        Target::Vulkan {
            version: VulkanVersion::Vulkan1_1,
            spirv_version: SpirvVersion::SPIRV1_3,
        }
    };
    let options = CompilerOptions {
        source_language: SourceLanguage::GLSL,
        target,
        version_profile: None,
        messages: glslang::ShaderMessage::DEFAULT,
    };
    let addresses = ((max_binding + 2) / 2 * 2).to_string();
    let mut defines = vec![(shape, Some("1")), ("VKX_ADDRESSES", Some(addresses.as_str()))];
    if bda {
        defines.push(("ACCESS_BDA", Some("1")));
    }
    let mut includes = ShaderDirIncludes {
        dir: lib.to_path_buf(),
        bda,
    };
    let what = format!("{} ({shape}{})", path.display(), if bda { ", bda" } else { "" });
    let input = ShaderInput::new(
        &source,
        ShaderStage::Compute,
        &options,
        Some(&defines[..]),
        Some(&mut includes),
    )
    .map_err(|e| format!("{what}: {e}"))?;
    let shader = glslang::Shader::new(compiler, input)
        .parse()
        .map_err(|e| format!("{what}: {e}"))?;
    shader.compile().map_err(|e| format!("{what}: {e}"))
}

fn main() {
    let dir = PathBuf::from("shaders/ops");
    let lib = PathBuf::from("shaders/lib");
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed=shaders");
    println!("cargo:rerun-if-changed=shaders/lib");
    println!("cargo:rerun-if-changed=shaders/ops");
    for e in fs::read_dir(&lib).expect("shaders/lib exists").flatten() {
        println!("cargo:rerun-if-changed={}", e.path().display());
    }
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    let compiler = Compiler::acquire().expect("glslang compiler is available once per process");

    let mut entries: Vec<PathBuf> = fs::read_dir(&dir)
        .expect("shaders/ops exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    entries.sort();
    let mut failures = Vec::new();
    for path in entries {
        println!("cargo:rerun-if-changed={}", path.display());
        if path.extension().and_then(|e| e.to_str()) != Some("comp") {
            continue;
        }
        let stem = path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or_default()
            .to_string();
        for (shape, define) in SHAPES {
            for bda in [false, true] {
                match compile(compiler, &lib, &path, define, bda) {
                    Ok(words) => {
                        let bytes: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
                        let suffix = if bda { ".bda" } else { "" };
                        fs::write(out.join(format!("{stem}.{shape}{suffix}.spv")), bytes)
                            .expect("OUT_DIR is writable");
                    }
                    Err(e) => failures.push(e),
                }
            }
        }
    }
    if !failures.is_empty() {
        for f in &failures {
            eprintln!("error: shader compilation failed: {f}");
        }
        panic!(
            "{} shader compilation error(s):\n{}",
            failures.len(),
            failures.join("\n")
        );
    }
}
