// What the view rays need wherever they are traced (view_trace.comp, and view_step.comp, the
// per-plane form kept as the test oracle): the finish of rays that leave the sweep, the
// highlight's footprint, and the records through which the view asks for the light of a plane.
#ifndef CAUSTICA_VIEW_GLSL
#define CAUSTICA_VIEW_GLSL

#include "sweep.glsl"

const int kMaxCrossings = 4;  // surfaces one ray may cross between two planes


// The fraction of light l that reaches p straight, outside the sweep: 0 behind an opaque object,
// Beer-Lambert through media (their refraction is not followed).
vec3 straightLight(vec3 p, uint l, float h) {
    vec3 toLight = -frame.lights[l].direction.xyz;
    vec3 tr = vec3(1.0);
    MeshHit meshHit;
    float t0 = 0.0, t1 = 3.0e38;
    if (clipToBox(p, toLight, frame.boundsMin.xyz, frame.boundsMax.xyz, t0, t1) && meshIntersect(p, toLight, 0.0, t1, meshHit))
        return vec3(0.0);  // a mesh is in the way
    for (int k = 1; k < 512; ++k) {
        vec3 q = p + toLight * (h * float(k));
        if (!inBounds(q)) return tr;
        int o = classify(q);
        if (isOpaque(o)) return vec3(0.0);
        tr *= exp(-extinctionAt(o, q - toLight * (0.5 * h)) * h);
    }
    return tr;
}

// The roughness that a surface's highlight shows over one pixel: the lobe's alpha widened by how
// much the normal turns across the pixel's footprint on the surface (geometric specular
// antialiasing, after Tokuyoshi and Kaplanyan 2019). A pixel shows the mean of the highlight
// over its footprint; a lobe sharper than the normal's turn across a pixel, evaluated at the
// pixel's centre alone, would put the lobe's whole peak into the one pixel that meets it (a
// sharp light on a smooth ball seen from afar). With normal differences dn_u, dn_v across the
// pixel, a lobe that falls inside it shows its mean over the pixel's normals, 1 / (|dn_u| |dn_v|)
// (the lobe integrates to 1 over the normals); GGX's peak 1 / (pi alpha^2) equals it when
// alpha^2 = (|dn_u|^2 + |dn_v|^2) / (2 pi). That is added to the lobe's alpha^2, kept below 0.18
// (where one pixel covers a whole curved surface). The footprint is the pixel's width at the
// hit's distance from the eye, times the beam's widening by the refractions on the way
// (`widening`) and by the surface's obliquity (1 / cos), both taken as the geometric mean over
// the two axes (one widens, the other does not).
float footprintRoughness(float alpha, int surface, vec3 hit, vec3 nOut, float widening, float cosV) {
    float pixel = 2.0 * frame.tanHalfFov / float(frame.height) * length(hit - frame.eye.xyz) *
                  sqrt(widening / max(cosV, 1e-2));
    vec3 u = normalize(cross(nOut, abs(nOut.x) < 0.9 ? vec3(1.0, 0.0, 0.0) : vec3(0.0, 1.0, 0.0)));
    vec3 v = cross(nOut, u);
    vec3 du = outwardNormal(surface, hit + u * pixel) - nOut, dv = outwardNormal(surface, hit + v * pixel) - nOut;
    float added = min((dot(du, du) + dot(dv, dv)) / (2.0 * PI), 0.18);
    return sqrt(alpha * alpha + added);
}

// How a refraction from cosI to cosT (of the angles with the normal) widens a beam across the
// plane of incidence: width cosT / cosI after it. Kept within [1/16, 16].
float refractionWidening(float cosI, float cosT) { return clamp(cosT / max(cosI, 1e-3), 1.0 / 16.0, 16.0); }


// A view ray's crossing of a surface, as view_trace.comp and view_step.comp (its per-plane form)
// both cross it: located by bisection between the points a, b either side of it (narrowed
// around it), the owner past it, the object whose surface it is, the analytic normal there, and
// the absorption of `medium` from x to the hit.
struct ViewCrossing {
    int objectB;     // the owner past the surface
    int surface;     // the object whose surface it is
    vec3 hit;
    vec3 nOut;       // the surface's outward normal
    vec3 n;          // the normal facing the ray
    vec3 absorbed;   // Beer-Lambert from x to the hit
};
ViewCrossing locateCrossing(vec3 x, vec3 d, int medium, int objectY, int bisections, inout vec3 a, inout vec3 b) {
    ViewCrossing c;
    c.objectB = bisectOwner(a, b, medium, objectY, bisections);
    c.hit = 0.5 * (a + b);
    c.absorbed = exp(-opticalDepth(medium, x, c.hit));
    c.surface = interfaceObject(medium, c.objectB);
    c.nOut = outwardNormal(c.surface, c.hit);
    c.n = dot(c.nOut, d) < 0.0 ? c.nOut : -c.nOut;  // facing the ray
    return c;
}

// The ray leaves a dielectric interface (Fresnel reflectance fr, from index n1 into n2): at total
// internal reflection it reflects and stays in the medium, from a; otherwise it refracts by
// Snell's law into objectB, from b, its throughput weighted by the transmission and the change of
// radiance across the interface, its beam widened by the refraction.
void leaveInterface(ViewCrossing c, float fr, float n1, float n2, vec3 a, vec3 b, inout vec3 x, inout vec3 d,
                    inout int medium, inout vec3 throughput, inout float widening) {
    vec3 n = c.n;
    if (fr >= 1.0) {  // total internal reflection: stays in the medium
        d = reflect(d, n);
        x = a;
    } else {
        throughput *= (1.0 - fr) * radianceRatio(n1, n2);
        vec3 dIn = d;
        d = refract(d, n, n1 / n2);
        widening *= refractionWidening(dot(n, -dIn), dot(-n, d));
        x = b;
        medium = c.objectB;
    }
}

// A view ray that can no longer reach the next plane (totally reflected inside glass, it turns
// back toward the camera or runs along the planes) leaves the sweep: its light buffers are gone.
// It is finished by marching it through the scene: refraction and Fresnel at interfaces as in the
// sweep, and at the receiver it meets, the environment and the lights as they arrive straight
// (shadowed by opaque objects, absorbed by media, not refracted); after four more total
// reflections it takes the environment. Returns the radiance it adds, before the path's
// throughput. Paths reflected several times inside glass are chaotic: the smallest change of
// where they start moves where they end.
vec3 finishOffSweep(vec3 x, vec3 d, int medium, vec3 env, int bisections) {
    float h = length(frame.boundsMax.xyz - frame.boundsMin.xyz) / 256.0;
    vec3 sum = vec3(0.0), beta = vec3(1.0);
    int reflections = 0;
    for (int k = 0; k < 1024; ++k) {
        vec3 y = x + d * h;
        vec3 a = x, b = y;
        int objectY;
        if (sceneHasMeshes()) {
            objectY = probeOwner(x, d, h, medium, 1, false, a, b);  // the owner at y, or a mesh before it
            if (objectY == medium && !inBounds(y)) return sum + beta * env * envInMedium(medium);
        } else {
            if (!inBounds(y)) return sum + beta * env * envInMedium(medium);
            objectY = classify(y);
        }
        if (objectY == medium) {
            beta *= exp(-extinctionAt(medium, x + d * (0.5 * h)) * h);
            x = y;
            continue;
        }
        ViewCrossing c = locateCrossing(x, d, medium, objectY, bisections, a, b);
        beta *= c.absorbed;
        vec3 n = c.n;
        if (isMetal(c.objectB)) {  // a mirror: on, reflected (counted with the total reflections)
            if (++reflections > 4) return sum + beta * env * envInMedium(medium);
            beta *= metalReflectance(metalOf(c.objectB), dot(n, -d));
            d = reflect(d, n);
            x = a;
            continue;
        }
        if (isOpaque(c.objectB)) {
            GpuMaterial m = receiverMaterial(c.objectB);
            vec3 lit = materialEnvAlbedo(m, dot(n, -d)) * env;
            for (uint l = 0u; l < lightCount(); ++l)
                lit += frame.lights[l].irradiance.rgb * straightLight(a + n * (0.5 * h), l, h) *
                       materialBrdfCos(m, n, -d, -frame.lights[l].direction.xyz);
            return sum + beta * lit;
        }
        float n1 = iorOf(medium), n2 = iorOf(c.objectB);
        float fr = fresnelDielectric(dot(n, -d), n1, n2);
        if (fr >= 1.0 && ++reflections > 4) return sum + beta * env * envInMedium(medium);
        if (fr < 1.0) sum += beta * fr * env;  // the reflected part sees the environment
        float widening = 1.0;  // the finish keeps no beam footprint
        leaveInterface(c, fr, n1, n2, a, b, x, d, medium, beta, widening);
    }
    return sum + beta * env * envInMedium(medium);
}

// ---------------------------------------------------------------------------------------------
// Light records (caustica_shared.h): VIEW_RECORD_VEC4S vec4s each, taken from a pool of
// frame.viewRecordPool (VIEW_RECORDS_PER_PIXEL per pixel, as far as one buffer holds them); each pixel
// keeps its records as a list.

layout(std430, set = 0, binding = BINDING_VIEW_RECORDS) buffer ViewRecordBuffer { vec4 viewRecords[]; };
layout(std430, set = 0, binding = BINDING_RECORD_INDEX) buffer RecordIndexBuffer { uint recordIndex[]; };

uint pixelCount() { return frame.width * frame.height; }
uint recordCapacity() { return frame.viewRecordPool; }
// The record index (caustica_shared.h, RECORD_INDEX_*): the header, per plane its count, first
// sorted slot and fill counter, per pixel its first record + 1 (0: none), per record the next
// record of its pixel + 1, then the record ids sorted by plane.
uint recordCountAt(uint j) { return RECORD_INDEX_HEADER + j; }
uint recordOffsetAt(uint j) { return RECORD_INDEX_HEADER + planeCount() + j; }
uint recordFillAt(uint j) { return RECORD_INDEX_HEADER + 2u * planeCount() + j; }
uint pixelHeadAt(ivec2 px) { return RECORD_INDEX_HEADER + 3u * planeCount() + uint(px.y) * frame.width + uint(px.x); }
uint recordNextAt(uint record) { return RECORD_INDEX_HEADER + 3u * planeCount() + pixelCount() + record; }
uint sortedRecordAt(uint i) { return RECORD_INDEX_HEADER + 3u * planeCount() + pixelCount() + recordCapacity() + i; }
uint recordBase(uint record) { return record * VIEW_RECORD_VEC4S; }

// Leaves a record on the pixel's list `head` (its first record + 1): the light of plane j - 1
// that point a (on the surface with normal n facing the ray, seen from v, in `medium`) reflects
// towards the eye, times `weight`. `alpha` is the highlight's roughness, or RECORD_RECEIVER for
// a receiver (object `into`'s material). Beyond the pool's capacity records are dropped and
// counted.
void leaveRecord(inout uint head, uint j, vec3 a, vec3 n, int medium, vec3 v, float alpha, vec3 weight, int into) {
    uint record = atomicAdd(recordIndex[RECORD_INDEX_TOTAL], 1u);
    if (record >= recordCapacity()) {
        atomicAdd(recordIndex[RECORD_INDEX_DROPPED], 1u);
        return;
    }
    uint b = recordBase(record);
    viewRecords[b] = vec4(a, float(j));
    viewRecords[b + 1u] = vec4(n, float(medium + 1));
    viewRecords[b + 2u] = vec4(v, alpha);
    viewRecords[b + 3u] = vec4(weight, float(into + 1));
    recordIndex[recordNextAt(record)] = head;
    head = record + 1u;
    atomicAdd(recordIndex[recordCountAt(j)], 1u);
}
void endRecords(ivec2 px, uint head) {
    if (recordCapacity() > 0u) recordIndex[pixelHeadAt(px)] = head;
}

vec3 mediumPathIntegral3(vec3 sigmaT, float len) {
    return vec3(mediumPathIntegral(sigmaT.r, len), mediumPathIntegral(sigmaT.g, len), mediumPathIntegral(sigmaT.b, len));
}

// A straight piece of a view ray inside `medium` (paper eq. 3-4), from x along d over len, seen
// through `throughput` at x (before the piece's extinction). Returns its emission times the
// throughput, in closed form for a homogeneous medium: E (1 - e^{-sigma_t len}) / sigma_t. In a
// scattering medium it leaves the records of its single scattering: the piece is cut where it
// crosses every frame.mediumStride-th plane, and each part between planes P - stride and P
// (depth) is a record of plane P (RECORD_MEDIUM, within firstPlane .. lastPlane) at the part's
// start, with its length, weighted by sigma_s and the path's transmittance up to it;
// view_answer.comp integrates each light over the part in closed form (the light attenuated from
// plane P - 1, the view path from the part's start: both exponentials fall linearly along it) and
// multiplies in the phase function towards the eye.
vec3 viewMediumPiece(inout uint records, vec3 x, vec3 d, float len, int medium, vec3 throughput, uint firstPlane,
                     uint lastPlane) {
    vec3 added = vec3(0.0);
    if (medium < 0 || !(len > 0.0) || (!HAS_EMISSION && !HAS_SCATTERING)) return added;
    vec3 mid = x + d * (0.5 * len);
    vec3 sigmaT = extinctionAt(medium, mid);
    if (HAS_EMISSION) added = throughput * emissionAt(medium, mid) * mediumPathIntegral3(sigmaT, len);
    if (!HAS_SCATTERING || frame.mediumStride <= 0.0 || lightCount() == 0u) return added;
    vec3 sigmaS = scatteringAt(medium, mid);
    if (!any(greaterThan(sigmaS, vec3(0.0)))) return added;
    float df = dot(d, frame.forward.xyz);
    if (df <= 1e-4) return added;
    float span = frame.mediumStride * frame.planeSpacing, z0 = depthOf(x);
    // The parts end where the piece crosses the planes m * stride, m counted from the one past x
    // (not from where each part ends: rounding there would cut slivers off).
    float first = floor((z0 - frame.firstPlaneDepth) / span) + 1.0, t0 = 0.0;
    for (int k = 0; k < 8192 && t0 < len; ++k) {
        float m = first + float(k);
        float t1 = min((frame.firstPlaneDepth + m * span - z0) / df, len);
        if (t1 <= t0) continue;
        uint j = uint(clamp(m * frame.mediumStride, float(firstPlane), float(lastPlane)));
        vec3 w = throughput * exp(-sigmaT * t0) * scatteringAt(medium, x + d * (0.5 * (t0 + t1)));
        // (Its normal's place holds the depth where the piece starts, the light looked up on
        // plane j - 1 having crossed the medium from there or from that plane, and the part's
        // length.)
        leaveRecord(records, j, x + d * t0, vec3(z0, t1 - t0, 0.0), medium, -d, RECORD_MEDIUM, w, medium);
        t0 = t1;
    }
    return added;
}

#endif
