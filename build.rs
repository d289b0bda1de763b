//! Compiles every `shaders/ops/*.comp` (kernels; `#include`s come from `shaders/lib/`) to SPIR-V
//! with glslang, once per shader variant, into `OUT_DIR`.
//!
//! Variants are selected with preprocessor defines: `VARIANT_WIDE` (several items per invocation,
//! wide vec4 accesses, for CPU devices) and `VARIANT_LANE` (one item per invocation, for GPUs).
//! A GLSL error fails the build and names the file and line.

use glslang::include::{IncludeHandler, IncludeResult, IncludeType};
use glslang::{
    Compiler, CompilerOptions, ShaderInput, ShaderSource, ShaderStage, SourceLanguage, SpirvVersion, Target,
    VulkanVersion,
};
use std::fs;
use std::path::{Path, PathBuf};

/// Variant name and the define that selects it.
const VARIANTS: [(&str, &str); 2] = [("wide", "VARIANT_WIDE"), ("lane", "VARIANT_LANE")];

struct ShaderDirIncludes {
    dir: PathBuf,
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
        Some(IncludeResult {
            name: header_name.to_string(),
            data,
        })
    }
}

fn compile(compiler: &Compiler, lib: &Path, path: &Path, define: &str) -> Result<Vec<u32>, String> {
    let text = fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let source = ShaderSource::from(text);
    let options = CompilerOptions {
        source_language: SourceLanguage::GLSL,
        target: Target::Vulkan {
            version: VulkanVersion::Vulkan1_1,
            spirv_version: SpirvVersion::SPIRV1_3,
        },
        version_profile: None,
        messages: glslang::ShaderMessage::DEFAULT,
    };
    let defines = [(define, Some("1"))];
    let mut includes = ShaderDirIncludes {
        dir: lib.to_path_buf(),
    };
    let input = ShaderInput::new(
        &source,
        ShaderStage::Compute,
        &options,
        Some(&defines[..]),
        Some(&mut includes),
    )
    .map_err(|e| format!("{}: {e}", path.display()))?;
    let shader = glslang::Shader::new(compiler, input)
        .parse()
        .map_err(|e| format!("{} ({define}): {e}", path.display()))?;
    shader
        .compile()
        .map_err(|e| format!("{} ({define}): {e}", path.display()))
}

fn main() {
    let dir = PathBuf::from("shaders/ops");
    let lib = PathBuf::from("shaders/lib");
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
        for (variant, define) in VARIANTS {
            match compile(compiler, &lib, &path, define) {
                Ok(words) => {
                    let bytes: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
                    fs::write(out.join(format!("{stem}.{variant}.spv")), bytes).expect("OUT_DIR is writable");
                }
                Err(e) => failures.push(e),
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
