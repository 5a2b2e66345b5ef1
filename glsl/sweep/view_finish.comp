#version 460
#extension GL_GOOGLE_include_directive : require
// After the last plane: rays still travelling see the environment (as it is seen from the medium
// they are in), and rays that ended on a receiver with deposits are shaded from the light the
// light rays deposited on it; the answered records of the pixel (view_answer.comp) add their
// light.
#include "view.glsl"

// The light that the lights with deposits bring to receiver o at p (seen along d, on the surface
// of object `surface`).
vec3 shadeReceiver(vec3 p, vec3 d, int o, int surface) {
    if (isMeshObject(o)) {  // the triangle met, just ahead of p (view_trace.comp stopped the ray there)
        float eps = crossingEps();
        int mesh;
        meshCrossing(p - d * eps, d, 4.0 * eps, mesh);
        if (mesh != o) return vec3(0.0);
    }
    GpuMaterial m = receiverMaterial(o);
    vec3 nOut = outwardNormal(surface, p);
    vec3 n = dot(nOut, d) < 0.0 ? nOut : -nOut;  // facing the ray
    vec3 v = -d;
    vec3 lit = vec3(0.0);
    for (uint l = 0u; l < lightCount(); ++l) {
        if (!lightDeposits(l)) continue;  // view_step.comp added its light
        DepositSample s = depositedLight(p, nOut, o, l);
        if (all(equal(s.irradiance, vec3(0.0)))) continue;
        // The BRDF for the rays' mean direction, kept just above the surface (a mean over rays
        // that all met it from in front lies in front, but for rounding).
        vec3 toLight = -s.direction;
        float nl = dot(n, toLight);
        if (nl < 1e-2) {
            toLight = normalize(toLight + (1e-2 - nl) * n);
            nl = dot(n, toLight);
        }
        lit += s.irradiance * materialBrdfCos(m, n, v, toLight) / max(nl, 1e-3);
    }
    return lit;
}

void main() {
    ivec2 px = ivec2(gl_GlobalInvocationID.xy);
    if (any(greaterThanEqual(px, ivec2(uvec2(frame.width, frame.height))))) return;
    vec4 radiance = imageLoad(viewRadiance, px);
    vec4 position = imageLoad(viewPosition, px);
    if (position.w == float(VIEW_ALIVE)) {
        int medium = int(imageLoad(viewDirection, px).w) - 1;  // a ray may leave the bounds inside a medium
        radiance.rgb += imageLoad(viewThroughput, px).rgb * frame.environment.rgb * envInMedium(medium);
    } else if (position.w == float(VIEW_RECEIVER)) {
        vec4 direction = imageLoad(viewDirection, px), throughput = imageLoad(viewThroughput, px);
        radiance.rgb += throughput.rgb * shadeReceiver(position.xyz, direction.xyz, int(direction.w) - 1, int(throughput.w));
    }
    if (recordCapacity() > 0u) {
        for (uint next = recordIndex[pixelHeadAt(px)]; next != 0u; next = recordIndex[recordNextAt(next - 1u)]) {
            vec4 r = viewRecords[recordBase(next - 1u)];
            if (r.w == RECORD_ANSWERED) radiance.rgb += r.rgb;
        }
    }
    imageStore(viewRadiance, px, vec4(radiance.rgb, 1.0));
}
