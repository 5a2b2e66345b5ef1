#version 460
#extension GL_GOOGLE_include_directive : require
// Reference light pass (light tracing): photons of the directional lights start uniformly over
// a rectangle perpendicular to the light whose projection covers the bounds, each carrying the
// flux E * area * lights (photon k belongs to light k mod lights; the host divides by the photons
// traced). They refract, reflect (Fresnel-weighted choice, total internal reflection) and are
// absorbed (Beer-Lambert) like camera paths. Only photons whose first interaction is a dielectric
// interface count (the camera pass's next-event estimation has every path whose first vertex is a
// directly lit receiver): at each receiver they meet, their contribution is connected to the
// eye through an unoccluded segment and added to the pixel it projects into, then the BRDF is
// sampled and the photon goes on.
//
// Pixel value = average radiance over the pixel's area A on the image plane at distance 1. A
// photon of flux P at x from direction l, seen from the eye along v at distance r and angle
// theta to the camera axis, adds P f(l, v) cos(theta_x) / (r^2 cos^3(theta) A): the image-plane
// area ds maps to solid angle ds cos^3(theta), and solid angle to surface area cos(theta_x)/r^2.
#include "reference.glsl"

// Adds value (>= 0, already scaled to fixed point) to 64-bit sums held as (lo, hi) uint pairs,
// rounding stochastically with `dither` in [0, 1) so that the fixed point is unbiased; integer
// addition is associative, so the result does not depend on the order in which photons arrive.
void splatChannel(uint base, uint channel, float value, float dither) {
    if (!(value > 0.0)) return;
    value = min(value, 1e18);
    float hiF = floor(value * (1.0 / 4294967296.0));
    float loF = value - hiF * 4294967296.0;
    uint lo = uint(min(floor(loF + dither), 4294967295.0));
    uint hi = uint(hiF);
    uint old = atomicAdd(splatSum[base][channel], lo);
    if (old + lo < old) hi += 1u;  // carry out of the low word
    if (hi != 0u) atomicAdd(splatSum[base + 1u][channel], hi);
}

// The eye connection of a photon at a receiver, visibility aside: false when it adds nothing
// (the eye behind the surface or the camera, outside the image, in another medium). The segment
// to the eye is traced by the one call of traceEvent in main().
bool eyeConnection(vec3 p, vec3 n, vec3 toLight, int medium, GpuMaterial m, vec3 flux, out vec3 value,
                   out uint base, out vec3 toEye, out float distance) {
    value = vec3(0.0);
    base = 0u;
    toEye = vec3(0.0);
    distance = 0.0;
    if (medium != eyeMedium()) return false;
    vec3 w = p - frame.eye.xyz;
    float cz = dot(w, frame.forward.xyz);
    if (cz <= 0.0) return false;
    float r = length(w);
    vec3 v = -w / r;  // towards the eye
    float nv = dot(n, v), nl = dot(n, toLight);
    if (nv <= 0.0 || nl <= 0.0) return false;
    float tanHalf = frame.tanHalfFov, aspect = frame.aspect;
    vec2 ndc = vec2(dot(w, frame.right.xyz) / (cz * tanHalf * aspect), -dot(w, frame.up.xyz) / (cz * tanHalf));
    vec2 pix = (ndc * 0.5 + 0.5) * vec2(uvec2(frame.width, frame.height));
    if (any(lessThan(pix, vec2(0.0))) || any(greaterThanEqual(pix, vec2(uvec2(frame.width, frame.height))))) return false;
    uvec2 px = min(uvec2(pix), uvec2(frame.width, frame.height) - 1u);
    vec3 f = materialBrdfCos(m, n, v, toLight) / nl;
    float cosTheta = cz / r;
    value = flux * f * (nv / (r * r * cosTheta * cosTheta * cosTheta * ref.pixelArea));
    if (!any(greaterThan(value, vec3(0.0)))) return false;
    base = 2u * (px.y * frame.width + px.x);
    toEye = v;
    distance = r;
    return true;
}

void splat(uint base, vec3 value, float dither) {
    float scale = ref.fixedPointScale;
    splatChannel(base, 0u, value.r * scale, dither);
    splatChannel(base, 1u, value.g * scale, dither);
    splatChannel(base, 2u, value.b * scale, dither);
}

// Photon density estimation at the visible points of this pass's camera paths: a photon of flux
// `flux` that reached `p` on `object` (of the given kind) from direction `toLight` adds
// flux f(toLight, v) / (pi r^2) times the camera path's throughput to the pixel of every visible
// point of that kind within the radius r on the same surface and side (normals facing alike).
// The points of a cell are visited in whatever order the camera pass linked them; the rounding
// of each addition is dithered by the photon and the point, not by the photon's random stream, so
// the sums stay independent of that order.
void gatherAt(uint kind, int object, vec3 p, vec3 n, vec3 toLight, vec3 flux, uint photon) {
    float r = push.radius;
    float norm = 1.0 / (PI * r * r);
    uint heads = ref.gridMask + 1u;
    ivec3 lo = gridCell(p - vec3(r)), hi = gridCell(p + vec3(r));
    for (int cz = lo.z; cz <= hi.z; ++cz)
        for (int cy = lo.y; cy <= hi.y; ++cy)
            for (int cx = lo.x; cx <= hi.x; ++cx) {
                uint link = grid[gridHash(ivec3(cx, cy, cz))];
                for (int guard = 0; link != 0u && guard < 65536; ++guard) {
                    uint point = link - 1u;
                    link = grid[heads + point];
                    uint slot = point % ref.visibleSlots;
                    if ((slot == REF_VISIBLE_RECEIVER) != (kind == REF_VISIBLE_RECEIVER)) continue;
                    VisiblePoint vp = visible[point];
                    if (int(vp.object) - 1 != object) continue;
                    vec3 w = vp.position - p;
                    if (dot(w, w) >= r * r || dot(vp.normal, n) <= 0.5) continue;
                    float nl = dot(vp.normal, toLight);
                    if (nl <= 0.0) continue;
                    vec3 f;
                    if (kind == REF_VISIBLE_RECEIVER) {
                        GpuMaterial m = materialAt(materialOf(object));
                        f = materialBrdfCos(m, vp.normal, vp.view, toLight) / nl;
                    } else {
                        float alpha = materialRoughness(materialOf(object));
                        f = vec3(cookTorrance(vp.normal, vp.view, toLight, alpha, vp.iorSide, vp.iorBeyond) / nl);
                    }
                    vec3 value = flux * f * vp.throughput.rgb * norm;
                    if (!any(greaterThan(value, vec3(0.0)))) continue;
                    uint pixel = point / ref.visibleSlots;
                    float dither = float(pcgHash(photon ^ pcgHash(point ^ 0x9e3779b9u)) >> 8) * (1.0 / 16777216.0);
                    splat(2u * pixel, value, dither);
                }
            }
}

void main() {
    uint item = gl_GlobalInvocationID.x;
    if (item >= push.count) return;
    uint photon = push.offset + item;
    if (photon >= push.items) return;
    rngInit(photon, 1u);
    uint lights = max(ref.lightCount, 1u);
    uint light = photon % lights;
    ReferenceLaunch launch = ref.launch[light];
    vec3 d = frame.lights[light].direction.xyz;
    vec3 x = launch.origin + rand() * launch.edgeU + rand() * launch.edgeV;
    vec3 flux0 = frame.lights[light].irradiance.rgb * (launch.area * float(lights));
    vec3 beta = vec3(1.0);  // throughput: the photon's flux is flux0 * beta
    float offset = surfaceOffset();
    bool density = densityEstimation();
    bool splatDirect = (ref.flags & REF_FLAG_LIGHT_TRACE_DIRECT) != 0u;

    bool entering;
    if (!enterBounds(x, d, entering)) return;
    int medium = -1;
    bool counts = splatDirect;  // the path's first interaction was a dielectric interface
    bool alive = true;
    int depth = 0;

    // A pending eye connection: its segment, the value and the pixel it adds to.
    bool connect = false;
    vec3 connectOrigin = vec3(0.0), connectDir = vec3(0.0), connectValue = vec3(0.0);
    float connectDistance = 0.0;
    uint connectBase = 0u;

    for (int step = 0; step < 4096 && (alive || connect); ++step) {
        // Inside a graded index the ray marches (gradedStep): each step's straight piece is traced
        // alone, and the ray bends between them.
        bool graded = !connect && !entering && HAS_TRANSFER && isGraded(medium);
        vec3 dEnd = d;
        float reach = INF;
        if (graded) {
            vec3 chord;
            reach = gradedStep(medium, x, dEnd, INF, chord);
            d = chord;
        }
        Event e = traceEvent(connect ? connectOrigin : x, connect ? connectDir : d, connect ? medium : medium,
                             connect ? connectDistance : reach, !connect && entering);
        if (connect) {
            if (!e.hit) splat(connectBase, connectValue, rand());
            connect = false;
            continue;
        }
        entering = false;
        if (graded && !e.hit) {  // the step stays in the medium
            beta *= exp(-opticalDepth(medium, x, x + d * reach));
            x += d * reach;
            d = dEnd;
            continue;
        }
        if (!e.hit) break;
        if (trackedMedium(medium)) {  // a participating medium: delta tracking, Henyey-Greenstein
            float tc;
            vec3 emitted = vec3(0.0);  // (a medium's emission is the camera pass's)
            int flight = deltaTrack(x, d, medium, e.t, beta, emitted, tc);
            if (flight == FLIGHT_ABSORBED) break;
            if (flight == FLIGHT_SCATTERED) {
                x += d * tc;
                d = henyeyGreensteinSample(d, phaseOf(medium), rand(), rand());
                ++depth;
                if (depth >= int(ref.maxDepth) || !any(greaterThan(beta, vec3(0.0))) || !survive(beta, depth)) alive = false;
                continue;
            }
        } else {
            beta *= exp(-opticalDepth(medium, x, x + d * e.t));
        }
        vec3 n = e.normal;
        vec3 toLight = -d;
        vec3 before = x + d * e.tBefore, after = x + d * e.tAfter;

        if (isMetal(e.owner)) {  // a mirror: the light it reflects is a caustic of its own
            counts = true;
            beta *= metalReflectance(metalOf(e.owner), dot(n, toLight));
            d = reflect(d, n);
            x = before + n * offset;
        } else if (isOpaque(e.owner)) {
            if (!counts) break;  // a directly lit receiver: the camera pass's
            if (density) gatherAt(REF_VISIBLE_RECEIVER, e.owner, before, n, toLight, flux0 * beta, photon);
            GpuMaterial m = receiverMaterial(e.owner);
            vec3 origin = before + n * offset;
            vec3 toEye;
            float r;
            connect = eyeConnection(before, n, toLight, medium, m, flux0 * beta, connectValue, connectBase, toEye, r);
            connectOrigin = origin;
            connectDir = toEye;
            // The eye may lie outside the bounds: the segment then only needs to be clear inside them.
            connectDistance = max(r - offset, 0.0);
            vec3 l;
            beta *= sampleReceiver(m, n, toLight, l);
            d = l;
            x = origin;
        } else {
            float n1 = iorOf(medium), n2 = iorOf(e.owner);
            // (A boundary that keeps the index bends no light: the camera pass's shadow rays pass it.)
            counts = counts || n1 != n2;
            if (density && medium >= 0 && n1 != n2)
                gatherAt(REF_VISIBLE_INTERFACE, interfaceObject(medium, e.owner), before, n, toLight, flux0 * beta, photon);
            float fr = fresnelDielectric(dot(n, toLight), n1, n2);
            if (rand() < fr) {
                d = reflect(d, n);
                x = before + n * offset;
            } else {
                d = refract(d, n, n1 / n2);  // flux is not scaled by the index: only radiance is
                x = after - n * offset;
                medium = e.owner;
            }
        }
        ++depth;
        if (depth >= int(ref.maxDepth) || !any(greaterThan(beta, vec3(0.0))) || !survive(beta, depth)) alive = false;
    }
}
