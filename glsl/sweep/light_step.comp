#version 460
#extension GL_GOOGLE_include_directive : require
// Light pass for plane j as the paper has it (LIGHT_GATHER, steps 3-6): trace each texel back to
// plane j-1, look up and filter intensity and direction there, attenuate (Beer-Lambert, Fresnel),
// bend by the index gradient, and scale by the area ratio A_{j-1} / A_j of the back-trace map,
// the Jacobian determinant from the back-traced points of the neighbouring texels (eq. 17-18),
// bounded per plane and in total by max_gain.
#include "sweep.glsl"

const ivec2 kNeighbours[5] = ivec2[5](ivec2(0, 0), ivec2(-1, 0), ivec2(1, 0), ivec2(0, -1), ivec2(0, 1));

void main() {
    bool run;
    ivec2 t = dispatchTexel(run);  // the swept texels of plane j
    if (!run) return;
    uint light = push.light, j = push.plane;
    int prev = lightLayer(light, j - 1u), cur = lightLayer(light, j);
    vec3 fwd = frame.forward.xyz;
    float spacing = frame.planeSpacing;
    vec3 lightDir = frame.lights[light].direction.xyz;

    vec3 p = lightTexelPoint(t, j, light);
    int objectHere = classify(p);
    if (isOpaque(objectHere)) {  // light does not enter opaque objects; the texel is not valid light
        imageStore(lightIntensity, ivec3(t, cur), vec4(0.0));
        imageStore(lightDirection, ivec3(t, cur), vec4(lightDir, 1.0));
        return;
    }

    // The back-trace map p -> p' of this texel and its four neighbours, with the directions the
    // same texels had on plane j-1.
    vec2 back[5];
    for (int k = 0; k < 5; ++k) {
        ivec2 tk = t + kNeighbours[k];
        vec3 dk = inLightGrid(tk) ? imageLoad(lightDirection, ivec3(tk, prev)).xyz : lightDir;
        vec3 pk = lightTexelPoint(tk, j, light);
        back[k] = lightTexelCoord(pk - dk * (spacing / max(dot(dk, fwd), 1e-3)), j - 1u, light);
    }
    mat2 jacobian = mat2(0.5 * (back[2] - back[1]), 0.5 * (back[4] - back[3]));
    float gain = frame.maxGain;
    float areaRatio = clamp(abs(determinant(jacobian)), 1.0 / gain, gain);

    // Refine the back-traced point with the direction found there, then look the light up.
    LightSample s0 = lookupLight(back[0], light, j - 1u, ANY_MEDIUM);
    vec3 q = p - s0.direction * (spacing / max(dot(s0.direction, fwd), 1e-3));
    LightSample s = filteredLight(lightTexelCoord(q, j - 1u, light), light, j - 1u, frame.filterWidth, ANY_MEDIUM);
    vec3 d = s.direction;
    float cosIn = max(dot(d, fwd), 1e-3);
    vec3 intensity = s.intensity * propagateThroughMedia(q, p, d).transmittance;
    // A mesh between the planes stops the light: the texel holds none. (It stays valid light: a
    // texel left out of the lookups, as inside an opaque object, would take its neighbours' light
    // on the next plane, where the mesh crosses the neighbouring columns a plane later.)
    MeshHit meshHit;
    if (sceneHasMeshes() && meshIntersect(q, normalize(p - q), 0.0, length(p - q), meshHit)) intensity = vec3(0.0);

    float cosOut = dot(d, fwd);
    if (cosOut <= 1e-3) {  // turned back against the sweep: this light cannot be followed further
        imageStore(lightIntensity, ivec3(t, cur), vec4(0.0, 0.0, 0.0, 1.0));
        imageStore(lightDirection, ivec3(t, cur), vec4(lightDir, 1.0));
        return;
    }
    // Flux through the planes: I_j (d_j.f) A_j = I_{j-1} (d_{j-1}.f) A_{j-1}.
    intensity *= areaRatio * cosIn / cosOut;
    intensity = min(intensity, gain * frame.lights[light].irradiance.rgb);
    imageStore(lightIntensity, ivec3(t, cur), vec4(intensity, 1.0));
    imageStore(lightDirection, ivec3(t, cur), vec4(d, texelMedium(objectHere)));
}
