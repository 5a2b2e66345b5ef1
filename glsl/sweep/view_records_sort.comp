#version 460
#extension GL_GOOGLE_include_directive : require
// After view_trace.comp: the records counted per plane get their first slot in the sorted list
// (a prefix sum over the planes, by one invocation: a few thousand additions) and the indirect
// dispatch that answers them on their plane (VIEW_ANSWER_GROUP records per workgroup).
#include "view.glsl"

layout(std430, set = 0, binding = BINDING_RECORD_DISPATCH) writeonly buffer RecordDispatchBuffer { uint recordDispatch[]; };

void main() {
    if (gl_GlobalInvocationID.x != 0u || gl_GlobalInvocationID.y != 0u) return;
    uint total = 0u;
    for (uint j = 0u; j < planeCount(); ++j) {
        uint count = recordIndex[recordCountAt(j)];
        recordIndex[recordOffsetAt(j)] = total;
        recordIndex[recordFillAt(j)] = 0u;
        recordDispatch[3u * j] = (count + VIEW_ANSWER_GROUP - 1u) / VIEW_ANSWER_GROUP;
        recordDispatch[3u * j + 1u] = 1u;
        recordDispatch[3u * j + 2u] = 1u;
        total += count;
    }
}
