#version 460
#extension GL_GOOGLE_include_directive : require
// Answers the records of plane j (an indirect dispatch of view_records_sort.comp's size), right
// after the light of plane j is resolved, while the light of plane j-1 is still in its layer:
// at a glass surface each light's Cook-Torrance highlight, at a receiver that looks the light up
// its BRDF, as view_step.comp shaded them on its plane; in a scattering medium the light scattered
// towards the eye by the phase function. The radiance, times the path's
// throughput, replaces the record (view_finish.comp adds it to the pixel).
#include "view.glsl"

void main() {
    uint i = gl_WorkGroupID.x * VIEW_ANSWER_GROUP + gl_LocalInvocationIndex;
    uint j = push.plane;
    if (i >= recordIndex[recordCountAt(j)]) return;
    uint b = recordBase(recordIndex[sortedRecordAt(recordIndex[recordOffsetAt(j)] + i)]);
    vec4 r0 = viewRecords[b], r1 = viewRecords[b + 1u], r2 = viewRecords[b + 2u], r3 = viewRecords[b + 3u];
    vec3 a = r0.xyz, n = r1.xyz, v = r2.xyz;
    int medium = int(r1.w) - 1, into = int(r3.w) - 1;
    vec3 lit = vec3(0.0);
    if (HAS_SCATTERING && r2.w == RECORD_MEDIUM) {  // single scattering in a medium: its weight holds sigma_s and the path
        // The view ray's part from a over r1.y. At its point s the light of plane j - 1 has come
        // through the medium from that plane (or from where the view's piece entered the medium,
        // r1.x, if that is nearer) over back / (l.f) + s (d.f) / (l.f), and the view path s
        // from a: the part's single scattering is E e^{-sigma_t back / (l.f)} times the integral
        // of e^{-sigma_t kappa s} over the part, kappa = 1 + (d.f) / (l.f), in closed form (an
        // optically thick medium scatters its light within the first millimetre of a part).
        float len = r1.y, g = phaseOf(medium);
        vec3 fwd = frame.forward.xyz, mid = a - v * (0.5 * len);
        float back = max(depthOf(a) - max(planeDepth(j - 1u), r1.x), 0.0);
        vec3 sigmaT = extinctionAt(medium, mid);
        for (uint l = 0u; l < lightCount(); ++l) {
            LightSample s = lightAt(mid, l, j, medium);
            float lf = max(dot(s.direction, fwd), 1e-3);
            float kappa = 1.0 + max(dot(-v, fwd), 0.0) / lf;
            lit += s.intensity * exp(-sigmaT * (back / lf)) * mediumPathIntegral3(sigmaT * kappa, len) *
                   henyeyGreenstein(dot(s.direction, v), g);
        }
    } else if (r2.w == RECORD_RECEIVER) {
        GpuMaterial m = materialAt(materialOf(into));
        for (uint l = 0u; l < lightCount(); ++l) {
            if (lightDeposits(l) && receiverSlot(into) >= 0) continue;  // view_finish.comp adds its light
            LightSample s = lightAt(a, l, j, medium);
            lit += s.intensity * materialBrdfCos(m, n, v, -s.direction);
        }
    } else {
        float n1 = iorOf(medium), n2 = iorOf(into);
        for (uint l = 0u; l < lightCount(); ++l) {
            LightSample s = lightAt(a, l, j, medium);
            // Light arriving from a spread of directions s (near a focus) widens the highlight to
            // the half vector's spread s/2 where that is wider than the lobe, with s^2 = 2 (1 -
            // coherence): the energy stays, the peak that one mean direction would put into one
            // pixel spreads.
            float spread = max(r2.w, sqrt(0.5 * (1.0 - s.coherence)));
            lit += s.intensity * cookTorrance(n, v, -s.direction, spread, n1, n2);
        }
    }
    viewRecords[b] = vec4(r3.rgb * lit, RECORD_ANSWERED);
}
