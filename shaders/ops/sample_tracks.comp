#version 450
// Samples keyframe tracks. Tracks are flat: track k owns times[offsets[k] .. offsets[k + 1]]
// and the same range of keys (quaternions, or xyz in vec4 for translation and scale tracks).
// Rotation tracks are 0 .. ntracks-1; for poses, translation tracks follow as ntracks ..
// 2 ntracks - 1 and scale tracks as 2 ntracks .. 3 ntracks - 1 in the same arrays.
//
// Item i of the chunk is either (AT_MODE = 0) track (i0 + i) % ntracks at time
// sample_times[j0 + (i0 + i) / ntracks], the pose layout out[j * ntracks + k]; or (AT_MODE = 1)
// track track[i] at time[i]. Out-of-range track indices (check 0) and non-finite times (check 1)
// are reported through the status buffer.
//
// Cubic tracks keep their tangents after all keys in `keys`: key g's in-tangent at
// keys[offsets[T] + 2g] and its out-tangent one later, T being the number of tracks (3 ntracks
// for poses), since offsets[T] is the key count. With INTERPOLATION = 4 each track k has its own
// interpolation code (0 to 3, as the modes) at offsets[T + 1 + k].
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "math.glsl"
#include "quat.glsl"

layout(push_constant) uniform Push {
    PUSH_HEADER;
    uint ntracks;
    uint i0;
    uint j0;
} pc;

layout(constant_id = 1) const uint INTERPOLATION = 0u; // 0 slerp, 1 nlerp, 2 step, 3 cubic, 4 per track
layout(constant_id = 2) const uint EXTRAPOLATION = 0u; // 0 clamp, 1 loop
layout(constant_id = 3) const uint POSES = 0u;         // 0: quaternion out, 1: T * R * S matrix out
layout(constant_id = 4) const uint AT_MODE = 0u;

#pragma vkxform buffer 1 readonly uint offsets
#pragma vkxform buffer 2 readonly float times
#pragma vkxform buffer 3 readonly vec4 keys
#pragma vkxform buffer 4 readonly float sample_times
#pragma vkxform buffer 5 readonly uint track
#pragma vkxform buffer 6 readonly float time
#pragma vkxform buffer 7 writeonly vec4 dst

// Largest float below 1.
const float ONE_BELOW = 1.0 - 5.96046448e-8;

// Tracks in the arrays: rotations, then translations and scales for poses.
uint total_tracks() {
    return POSES != 0u ? 3u * pc.ntracks : pc.ntracks;
}

// The interpolation of track k: the call's, or the track's own.
uint mode_of(uint k) {
    return INTERPOLATION == 4u ? offsets[total_tracks() + 1u + k] : INTERPOLATION;
}

// The cubic Hermite curve between keys p0 and p1 with out-tangent m0 of the first, in-tangent
// m1 of the second, over a segment of dt (the association order of vkxform::cpu::sample).
vec4 hermite(vec4 p0, vec4 m0, vec4 p1, vec4 m1, float u, float dt) {
    float v = 1.0 - u;
    float u2 = u * u;
    float h00 = (1.0 + 2.0 * u) * (v * v);
    float h10 = u * (v * v);
    float h01 = u2 * (3.0 - 2.0 * u);
    float h11 = u2 * (u - 1.0);
    return p0 * h00 + m0 * (h10 * dt) + p1 * h01 + m1 * (h11 * dt);
}

// The cubic segment from key `key` of any track: keys and tangents.
vec4 cubic(uint key, float u, float dt) {
    uint tb = offsets[total_tracks()] + 2u * key;
    return hermite(keys[key], keys[tb + 1u], keys[key + 1u], keys[tb + 2u], u, dt);
}

// Finds the key segment of track k at time t: returns (key index, u) packed, u in [0, 1), and
// the segment's length.
void locate(uint k, float t, out uint key, out float u, out float dt) {
    uint lo = offsets[k];
    uint hi = offsets[k + 1u] - 1u; // last key
    float first = times[lo];
    float last = times[hi];
    if (EXTRAPOLATION == 1u && hi > lo && !(t >= first && t < last)) {
        // `precise`: no fused multiply-add here, so that a time near the loop seam lands on the
        // same side as in the f32 CPU reference.
        precise float period = last - first;
        precise float rel = t - first;
        precise float m = rel - period * floor(rel / period);
        m = (m >= 0.0 && m < period) ? m : 0.0;
        float mapped = first + m;
        t = mapped < last ? mapped : first;
    }
    // First guess the segment from the key spacing (exact for evenly spaced keys, as baked
    // animation has) and check it against the two key times. Only where the guess is wrong, a
    // branch-free binary search over the segments lo .. hi-1 finds the last key time <= t: it
    // runs ceil(log2(segments)) times with a select instead of a branch around the load, and
    // keeps the time it found. Either way the segment is the same. Times before the first key
    // or from the last key on give that key itself (u = 0).
    uint segs = hi - lo;
    float pos = (t - first) * (float(segs) / (last - first));
    // Clamped as a float first: NaN (one-key tracks), infinities and values past 2^32 have no
    // defined conversion to uint. NaN fails the comparison and becomes 0.
    float guess = pos >= 0.0 ? min(pos, float(max(segs, 1u) - 1u)) : 0.0;
    uint g = lo + uint(guess);
    float tg = times[g];
    float tb = times[min(g + 1u, hi)];
    bool hit = tg <= t && t < tb;
    uint a = hit ? g : lo;
    float ta = hit ? tg : first;
    uint len = hit ? 0u : segs;
    while (len > 1u) {
        uint step = len / 2u;
        float tm = times[a + step];
        bool right = tm <= t;
        a = right ? a + step : a;
        ta = right ? tm : ta;
        len -= step;
    }
    if (!hit) {
        tb = times[min(a + 1u, hi)];
    }
    bool outside = t <= first || t >= last;
    key = t >= last ? hi : a;
    precise float du = t - ta;
    dt = tb - ta;
    u = outside ? 0.0 : min(du / dt, ONE_BELOW);
}

vec4 sample_rotation(uint k, float t) {
    uint key;
    float u, dt;
    locate(k, t, key, u, dt);
    vec4 a = keys[key];
    uint mode = mode_of(k);
    if (u == 0.0 || mode == 2u) {
        return a;
    }
    vec4 b = keys[key + 1u];
    if (mode == 3u) {
        return normalize4(cubic(key, u, dt));
    }
    return mode == 1u ? quat_nlerp(a, b, u) : quat_slerp(a, b, u);
}

vec3 sample_vec3(uint k, float t) {
    uint key;
    float u, dt;
    locate(k, t, key, u, dt);
    vec3 a = keys[key].xyz;
    uint mode = mode_of(k);
    if (u == 0.0 || mode == 2u) {
        return a;
    }
    if (mode == 3u) {
        return cubic(key, u, dt).xyz;
    }
    return a * (1.0 - u) + keys[key + 1u].xyz * u;
}

void main() {
    uint i = unit_index(pc.base);
    if (i >= pc.count) {
        return;
    }
    uint k;
    float t;
    if (AT_MODE != 0u) {
        k = track[i];
        t = time[i];
        bool bad_track = k >= pc.ntracks;
        bool bad_time = non_finite(t);
        if (bad_track) {
            report_bad(0u, i);
        }
        if (bad_time) {
            report_bad(1u, i);
        }
        if (bad_track || bad_time) {
            k = 0u;
            t = 0.0;
        }
    } else {
        uint q = pc.i0 + i;
        k = q % pc.ntracks;
        t = sample_times[pc.j0 + q / pc.ntracks];
    }
    vec4 r = sample_rotation(k, t);
    if (POSES == 0u) {
        dst[i] = r;
        return;
    }
    vec3 tr = sample_vec3(pc.ntracks + k, t);
    vec3 s = sample_vec3(2u * pc.ntracks + k, t);
    mat3 m = quat_to_mat3(r);
    dst[4u * i] = vec4(m[0] * s.x, 0.0);
    dst[4u * i + 1u] = vec4(m[1] * s.y, 0.0);
    dst[4u * i + 2u] = vec4(m[2] * s.z, 0.0);
    dst[4u * i + 3u] = vec4(tr, 1.0);
}
