#version 450
// Does nothing: one workgroup of it measures what every call pays before any work (submit,
// dispatch, signal, wake up).
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(push_constant) uniform Push {
    PUSH_HEADER;
} pc;

void main() {
    if (pc.count == 0xFFFFFFFFu) {
        report_bad(0u, 0u);
    }
}
