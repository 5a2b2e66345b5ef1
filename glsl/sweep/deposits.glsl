// Part of sweep.glsl: the light deposited on receivers, read back where the view meets them
// (the columns of the light grid that meet a receiver, the deposits' irradiance and direction).
#ifndef CAUSTICA_SWEEP_DEPOSITS_GLSL
#define CAUSTICA_SWEEP_DEPOSITS_GLSL

// Whether the column of texel t of light `light` meets receiver o near p: where it crosses the
// tangent plane at p (outward normal nOut) lies just under the surface (a flat receiver, one the
// bounds clip to a thin layer), or the column enters o within three texels of that crossing (a
// curved one). Columns that miss the receiver (beyond the bounds, past an edge, past a ball's
// outline as the light sees it) hold no deposits of its surface around p.
bool columnMeetsReceiver(ivec2 t, vec3 p, vec3 nOut, int o, uint light) {
    vec3 l = frame.lights[light].direction.xyz, c = lightTexelPoint(t, 0u, light);
    float ln = dot(l, nOut);
    // Along the tangent plane (the column grazes it): the column's point nearest p.
    vec3 q = abs(ln) > 1e-3 ? c + l * (dot(p - c, nOut) / ln) : c + l * dot(p - c, l);
    float reach = 3.0 * max(frame.lightTexel.x, frame.lightTexel.y) / max(abs(ln), 0.2);
    if (isMeshObject(o)) {  // a mesh has no inside: the column meets one of its triangles near q
        MeshHit h;
        return meshIntersect(q - l * reach, l, 0.0, 2.0 * reach, h) && meshObjectOf(h) == o;
    }
    if (classify(q - nOut * (1e-4 * length(frame.boundsMax.xyz - frame.boundsMin.xyz))) == o) return true;
    for (int k = 0; k < 16; ++k)
        if (classify(q + l * (reach * ((float(k) + 0.5) / 8.0 - 1.0))) == o) return true;
    return false;
}

// The light of light `light` deposited on receiver o (which has a slot) around p, bilinear in
// the light's column coordinates over the texels whose columns meet the receiver there: the
// irradiance of the receiver's surface (outward normal nOut) and the flux-weighted mean direction
// of the rays that met it there. A column's area on the grid is the surface's area times
// |n.l| / (l.f) for the light's direction l, so a deposit of flux F per texel is the irradiance
// F |n.l| / (l.f), whatever directions the rays had. The scene's `filter` is not applied: each
// deposit is already spread over the ray's footprint, and the deposits are read where the rays
// met the surface, not where a plane cut the beam, so softening them only spreads a caustic.
struct DepositSample {
    vec3 irradiance;
    vec3 direction;
};
DepositSample depositedLight(vec3 p, vec3 nOut, int o, uint light) {
    vec2 f = lightColumnCoord(p, light);
    uint base = receiverFluxBase(light, uint(receiverSlot(o))), c = lightTexels();
    vec2 b = floor(f), w = f - b;
    // Set 0: every texel in the grid; set 1: those whose columns meet the receiver.
    vec3 flux[2] = vec3[2](vec3(0.0), vec3(0.0)), dsum[2] = vec3[2](vec3(0.0), vec3(0.0));
    float sumW[2] = float[2](0.0, 0.0);
    for (int k = 0; k < 4; ++k) {
        ivec2 off = ivec2(k & 1, k >> 1), t = ivec2(b) + off;
        if (!inLightGrid(t)) continue;
        float bw = (off.x == 1 ? w.x : 1.0 - w.x) * (off.y == 1 ? w.y : 1.0 - w.y);
        if (bw <= 0.0) continue;
        uint i = base + texelOffset(t);
        vec3 fl = vec3(lightFlux[i], lightFlux[i + c], lightFlux[i + 2u * c]);
        vec3 ds = vec3(lightFlux[i + 3u * c], lightFlux[i + 4u * c], lightFlux[i + 5u * c]);
        // Rays that travel out of the surface here met another face on the same column (the one
        // the light meets first, an opaque ball's lit side behind its dark side): none of it
        // reaches this face, which counts the texel as dark.
        if (dot(ds, nOut) > 0.0) {
            fl = vec3(0.0);
            ds = vec3(0.0);
        }
        // (A mesh's texel that holds flux met the mesh on this column: only its dark texels need
        // the query, which costs a traversal of the hierarchy.)
        bool meets = isMeshObject(o) && any(greaterThan(fl, vec3(0.0)));
        for (int set = 0; set < 2; ++set) {
            if (set == 1 && !meets && !columnMeetsReceiver(t, p, nOut, o, light)) continue;
            flux[set] += bw * fl;
            dsum[set] += bw * ds;
            sumW[set] += bw;
        }
    }
    int set = sumW[1] > 1e-6 ? 1 : 0;
    vec3 l = frame.lights[light].direction.xyz;
    DepositSample s;
    s.irradiance = sumW[set] > 1e-6 ? flux[set] / sumW[set] * abs(dot(nOut, l)) / max(dot(l, frame.forward.xyz), 1e-3)
                                    : vec3(0.0);
    s.direction = length(dsum[set]) > 0.0 ? normalize(dsum[set]) : l;
    return s;
}

#endif
