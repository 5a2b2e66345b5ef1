#version 460
#extension GL_GOOGLE_include_directive : require
// Light that goes straight, in one step per ray (the forward transport, where every receiver is
// lit by deposits): a light ray that no transparent object can refract yet keeps its own texel
// column, so it needs no plane-by-plane sweep. Each ray of light push.light follows its column
// from the first plane (push.resolved.x) up to the plane where the light passes start stepping
// it (the first plane whose stepped texels, BINDING_LIGHT_PLAN, hold its texel; they only grow),
// probing plane by plane only where the column crosses a receiver's box, exactly as
// light_splat.comp probes a straight ray: where it meets a receiver it deposits its flux there
// and ends; a ray that lands inside an opaque object ends too. Runs once, after light_init.comp.
#include "light.glsl"

layout(std430, set = 0, binding = BINDING_LIGHT_PLAN) readonly buffer LightPlanBuffer { uvec4 lightPlan[]; };

// The first plane in [first, last] whose stepped texels hold t, last + 1 where none does.
uint firstSteppedPlane(ivec2 t, uint light, uint first, uint last) {
    uint base = light * planeCount(), lo = first, hi = last + 1u;
    while (lo < hi) {
        uint mid = (lo + hi) / 2u;
        if (inTexelRect(t, lightPlan[base + mid])) hi = mid;
        else lo = mid + 1u;
    }
    return lo;
}

void main() {
    ivec2 t = ivec2(gl_GlobalInvocationID.xy);
    if (!inLightGrid(t)) return;
    uint light = push.light, first = push.resolved.x, last = push.resolved.y;
    LightRay ray = loadLightRay(t, light, first - 1u);
    if (!lightRayAlive(ray)) return;
    uint stop = firstSteppedPlane(t, light, first, last);  // from there on the light passes step it
    if (stop <= first) return;

    // The planes where the column can meet a functional receiver: its line clipped by their boxes.
    vec3 d = ray.dir, fwd = frame.forward.xyz;
    float cosIn = dot(d, fwd);
    if (cosIn <= 1e-3) return;
    vec3 origin = lightGridPoint(vec2(t), first - 1u, light);
    // The meshes: the column's first triangle before the stepped planes, found at once (a mesh
    // around everything, a room, would otherwise be probed on every plane).
    int mesh = -1;
    float tMesh = 3.0e38;
    if (sceneHasMeshes()) {
        float tEnd = (planeDepth(stop - 1u) - depthOf(origin)) / cosIn;
        float tm = tEnd > 0.0 ? meshCrossing(origin, d, tEnd, mesh) : 0.0;
        if (mesh >= 0) tMesh = tm;
    }
    float margin = 1e-4 * length(frame.boundsMax.xyz - frame.boundsMin.xyz) + 1e-6;
    float zFrom = 3.0e38, zTo = -3.0e38;
    for (uint o = 0u; o < fieldObjectCount(); ++o) {
        if (receiverSlot(int(o)) < 0 || !all(lessThanEqual(objectBoxMin(o).xyz, objectBoxMax(o).xyz))) continue;
        float s0 = 0.0, s1 = min(tMesh, 3.0e38);
        if (!clipToBox(origin, d, objectBoxMin(o).xyz - margin, objectBoxMax(o).xyz + margin, s0, s1)) continue;
        zFrom = min(zFrom, depthOf(origin + d * s0));
        zTo = max(zTo, depthOf(origin + d * s1));
    }
    if (zFrom > zTo && mesh < 0) return;  // it meets no receiver before the light passes take it
    // Its neighbours go straight too (a neighbour that may have been refracted would have put
    // this texel among the stepped ones): the footprint of light_splat.comp's straight rays.
    vec2 here = straightOn(ray, light);
    LightRay nu = ray, nv = ray;
    nu.pos += vec2(1.0, 0.0);
    nv.pos += vec2(0.0, 1.0);
    vec2 h = clamp(abs(straightOn(nu, light) - here) + abs(straightOn(nv, light) - here), vec2(1.0),
                   vec2(float(MAX_SPLAT_RADIUS)));
    bool ends = false;
    if (zFrom <= zTo) {
        // Plane step k covers the depths from plane k-1 to plane k.
        float kFrom = max(float(first), floor((zFrom - frame.firstPlaneDepth) / frame.planeSpacing));
        float kTo = min(float(stop - 1u), ceil((zTo - frame.firstPlaneDepth) / frame.planeSpacing) + 1.0);
        float step = frame.planeSpacing / max(cosIn, 1e-3);
        for (float k = kFrom; k <= kTo && !ends; k += 1.0) {
            uint j = uint(k);
            vec3 a = lightGridPoint(ray.pos, j - 1u, light);
            vec3 b = a + d * step;
            if (sceneHasMeshes() && dot(a - origin, d) >= tMesh) break;  // the mesh comes first
            if (!nearReceiver(a, b, 1e-4 * frame.planeSpacing)) continue;
            vec3 pa, pb;
            int o = probeFields(a, d, step, -1, kLightProbes, lightSolvesCrossings(), pa, pb);
            if (o >= 0) {
                o = bisectOwner(pa, pb, -1, o, int(frame.bisectionSteps));
                vec3 hit = 0.5 * (pa + pb);
                if (sceneHasMeshes() && dot(hit - origin, d) >= tMesh) break;  // behind the mesh
                int slot = receiverSlot(o);
                if (slot >= 0)
                    splatTent(receiverFluxBase(light, uint(slot)), false, snapToTexel(lightColumnCoord(hit, light)), h,
                              ray.flux, d);
                ends = true;
            } else if (isOpaque(classify(b)) && (!sceneHasMeshes() || dot(b - origin, d) < tMesh)) {
                ends = true;  // it lands inside an opaque object
            }
        }
    }
    if (!ends && mesh >= 0) {  // it meets the mesh first and deposits there
        int slot = receiverSlot(mesh);
        if (slot >= 0)
            splatTent(receiverFluxBase(light, uint(slot)), false, snapToTexel(lightColumnCoord(origin + d * tMesh, light)),
                      h, ray.flux, d);
        ends = true;
    }
    if (ends) {
        LightRay dead = ray;
        dead.flux = vec3(0.0);
        storeLightRay(t, light, 0u, dead);
        storeLightRay(t, light, 1u, dead);
    }
}
