#version 460
#extension GL_GOOGLE_include_directive : require
// After view_records_sort.comp: each pixel's records (its list) go into their plane's part of the sorted
// list (in any order within a plane: each record is answered into its own slot).
#include "view.glsl"

void main() {
    ivec2 px = ivec2(gl_GlobalInvocationID.xy);
    if (any(greaterThanEqual(px, ivec2(uvec2(frame.width, frame.height))))) return;
    for (uint next = recordIndex[pixelHeadAt(px)]; next != 0u; next = recordIndex[recordNextAt(next - 1u)]) {
        uint record = next - 1u, j = uint(viewRecords[recordBase(record)].w);
        uint slot = recordIndex[recordOffsetAt(j)] + atomicAdd(recordIndex[recordFillAt(j)], 1u);
        recordIndex[sortedRecordAt(slot)] = record;
    }
}
