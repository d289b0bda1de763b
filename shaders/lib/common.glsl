// Shared declarations for every vkxform kernel.
//
// Binding 0 is the status buffer: a kernel that validates its input records, for each of its
// checks, the lowest bad item index of the chunk with atomicMin (the host initialises every slot
// to 0xFFFFFFFF). Bindings 1.. are the kernel's table in its operation file (src/ops/*.rs), which
// names each binding as the shader names its array; a test checks the two agree.
//
// Every push-constant block starts with PUSH_HEADER: `base` is the first unit (invocation) of this
// dispatch inside the chunk (a chunk may need several dispatches when it has more workgroups than
// maxComputeWorkGroupCount allows), `count` the number of items in the chunk. With buffer device
// addresses (ACCESS_BDA) the address of every binding follows, `addr[binding]`, then the kernel's
// parameters.
//
// Storage buffers are declared with `#pragma vkxform buffer BINDING [QUALIFIERS] TYPE NAME`, which
// build.rs expands into a descriptor binding or a buffer reference; either way the shader reads
// and writes `NAME[i]`.

#ifdef ACCESS_BDA
#extension GL_EXT_buffer_reference : require
#extension GL_EXT_buffer_reference_uvec2 : require
#endif

// Specialization constant 0 is the local size; 1 to 4 are a kernel's modes (declared by the
// kernel, zero by default), so that a driver compiles only the chosen mode's code.
layout(local_size_x_id = 0) in;

#ifdef ACCESS_BDA
#define PUSH_HEADER uint base; uint count; uint pad0; uint pad1; uvec2 addr[VKX_ADDRESSES]
#else
#define PUSH_HEADER uint base; uint count; uint pad0; uint pad1
#endif

#pragma vkxform buffer 0 uint first_bad

// Invocation index of this lane inside the chunk.
uint unit_index(uint base) {
    return gl_GlobalInvocationID.x + base;
}

// Records item `i` of the chunk as failing check `check` (its position in the kernel's check
// list); the host reports the lowest item, and for one item the first check. A macro, so that
// it expands where the push constants are declared.
#define report_bad(check, i) atomicMin(first_bad[(check)], (i))

// True when `x` is NaN or infinite. Integer test, so it survives fast-math compilers.
bool non_finite(float x) {
    return (floatBitsToUint(x) & 0x7f800000u) == 0x7f800000u;
}

bool any_non_finite(vec4 v) {
    return non_finite(v.x) || non_finite(v.y) || non_finite(v.z) || non_finite(v.w);
}

// Packed 12-byte xyz items read as vec4: 3 vec4 hold exactly 4 items.
void unpack4(vec4 a, vec4 b, vec4 c, out vec3 p0, out vec3 p1, out vec3 p2, out vec3 p3) {
    p0 = a.xyz;
    p1 = vec3(a.w, b.xy);
    p2 = vec3(b.zw, c.x);
    p3 = c.yzw;
}

void pack4(vec3 p0, vec3 p1, vec3 p2, vec3 p3, out vec4 a, out vec4 b, out vec4 c) {
    a = vec4(p0, p1.x);
    b = vec4(p1.yz, p2.xy);
    c = vec4(p2.z, p3);
}

// p' = M p for an affine M (w = 1), in the association order of glam's Mat4::transform_point3.
vec3 affine_apply(mat4 m, vec3 p) {
    return ((m[0].xyz * p.x + m[1].xyz * p.y) + m[2].xyz * p.z) + m[3].xyz;
}

// Largest deviation of an affine matrix's bottom row from (0, 0, 0, 1); same as glam's assertion
// and crate::affine::AFFINE_TOLERANCE.
const float AFFINE_TOLERANCE = 1e-6;
