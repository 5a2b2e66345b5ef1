// Part of sweep.glsl: the light grid of every plane (its points and texel coordinates), the
// light flux buffer and its indices, receiver slots, the forward transport's light rays, and the
// lookups of the light on a plane with their filtering.
#ifndef CAUSTICA_SWEEP_LIGHT_GRID_GLSL
#define CAUSTICA_SWEEP_LIGHT_GRID_GLSL

// The point at continuous grid coordinates f of light `light`'s grid on plane j (texel centres at
// integers; see GpuLight.gridOrigin).
vec3 lightGridPoint(vec2 f, uint j, uint light) {
    vec2 origin = frame.lights[light].gridOrigin, shear = frame.lights[light].gridShear;
    vec2 c = origin + f * frame.lightTexel + float(j) * shear;
    return frame.eye.xyz + c.x * frame.right.xyz + c.y * frame.up.xyz + planeDepth(j) * frame.forward.xyz;
}
vec3 lightTexelPoint(ivec2 t, uint j, uint light) { return lightGridPoint(vec2(t), j, light); }

// Continuous grid coordinates of p on plane j (texel centres at integers).
vec2 lightTexelCoord(vec3 p, uint j, uint light) {
    vec2 origin = frame.lights[light].gridOrigin, shear = frame.lights[light].gridShear;
    vec3 d = p - frame.eye.xyz;
    return (vec2(dot(d, frame.right.xyz), dot(d, frame.up.xyz)) - origin - float(j) * shear) / frame.lightTexel;
}

ivec2 lightGridSize() { return ivec2(uvec2(frame.lightWidth, frame.lightHeight)); }

// The light flux buffer: the ledger, then per light the flux splatted onto the next plane, then
// per light and receiver slot the flux deposited on the receiver (LIGHT_FLUX_CHANNELS floats per
// texel each).
layout(std430, set = 0, binding = BINDING_LIGHT_FLUX) buffer LightFluxBuffer { float lightFlux[]; };

uint lightTexels() { return uint(lightGridSize().x * lightGridSize().y); }
uint texelOffset(ivec2 t) { return uint(t.y * lightGridSize().x + t.x); }
// Index of channel 0 of texel 0 of light `light`'s splat targets, and of its deposits on
// receiver slot `slot`; channel c of texel t is at base + c * lightTexels() + texelOffset(t).
uint planeFluxBase(uint light) { return LIGHT_FLUX_HEADER + light * LIGHT_FLUX_CHANNELS * lightTexels(); }
uint receiverFluxBase(uint light, uint slot) {
    return LIGHT_FLUX_HEADER + (frame.lightCount + light * frame.receiverSlots + slot) * LIGHT_FLUX_CHANNELS * lightTexels();
}
uint fluxIndex(uint light, uint channel, ivec2 t) { return planeFluxBase(light) + channel * lightTexels() + texelOffset(t); }
bool inLightGrid(ivec2 t) { return all(greaterThanEqual(t, ivec2(0))) && all(lessThan(t, lightGridSize())); }

// The receiver slot of object o (its deposits), -1 where it has none (a transparent object, one
// beyond the slots, or no deposits at all: the backward transport, or they did not fit).
int receiverSlot(int o) {
    if (o < 0) return -1;
    uint s = objectReceiverSlot(o);
    return s == 0u || s > frame.receiverSlots ? -1 : int(s) - 1;
}
// Whether light `light` deposits its flux on the receivers (GpuLight.deposits): where its
// grid is too coarse for the bounds (light nearly across the view), receivers look it up.
bool lightDeposits(uint light) { return frame.receiverSlots > 0u && frame.lights[light].deposits > 0.5; }

// Continuous grid coordinates of the column of light `light` through p: p moved along the light's
// direction onto plane 0 (the grid is sheared along the light, so every plane gives the same).
// The deposits on receivers are kept by these coordinates.
vec2 lightColumnCoord(vec3 p, uint light) {
    vec2 origin = frame.lights[light].gridOrigin, shear = frame.lights[light].gridShear;
    vec3 d = p - frame.eye.xyz;
    float s = (depthOf(p) - frame.firstPlaneDepth) / frame.planeSpacing;
    return (vec2(dot(d, frame.right.xyz), dot(d, frame.up.xyz)) - origin - s * shear) / frame.lightTexel;
}

// Whether the box around segment a-b, grown by `margin`, meets the box of an object with a
// receiver slot: there a light ray may meet a receiver and deposit its flux.
bool nearReceiver(vec3 a, vec3 b, float margin) {
    if (frame.receiverSlots == 0u) return false;
    vec3 lo = min(a, b) - margin, hi = max(a, b) + margin;
    for (uint o = 0u; o < frame.objectCount; ++o)
        if (receiverSlot(int(o)) >= 0 && objectBoxMeets(o, lo, hi)) return true;
    return false;
}

// The texel of this invocation of a light pass (push.texels), and whether it is one to run.
ivec2 dispatchTexel(out bool run) {
    ivec2 t = ivec2(gl_GlobalInvocationID.xy) + ivec2(push.texels.xy);
    run = all(lessThan(t, ivec2(push.texels.zw))) && inLightGrid(t);
    return t;
}
// Whether texel t lies in the rectangle r (x0, y0, x1, y1; x1, y1 exclusive), and whether it is
// one of the swept texels of plane push.plane (push.swept, which lies within the grid).
bool inTexelRect(ivec2 t, uvec4 r) { return all(greaterThanEqual(t, ivec2(r.xy))) && all(lessThan(t, ivec2(r.zw))); }
bool sweptTexel(ivec2 t) { return inTexelRect(t, push.swept); }
int lightLayer(uint light, uint j) { return int(2u * light + (j & 1u)); }

// The forward transport's light rays: one per texel of the grid's first plane, each with its own
// position on the plane (grid coordinates), direction and flux (per texel area, through the
// plane), kept for two planes (by parity, one buffer each) so that a pass reads plane j-1 and
// writes plane j.
layout(std430, set = 0, binding = BINDING_LIGHT_RAYS) buffer LightRayBufferEven { vec4 lightRaysEven[]; };
layout(std430, set = 0, binding = BINDING_LIGHT_RAYS_ODD) buffer LightRayBufferOdd { vec4 lightRaysOdd[]; };

struct LightRay {
    vec2 pos;
    vec3 dir;
    vec3 flux;
};

uint lightRayIndex(ivec2 t, uint light) {
    ivec2 size = lightGridSize();
    return (light * uint(size.x * size.y) + uint(t.y * size.x + t.x)) * LIGHT_RAY_VEC4S;
}
LightRay loadLightRay(ivec2 t, uint light, uint j) {
    uint i = lightRayIndex(t, light);
    bool odd = (j & 1u) != 0u;
    vec4 a = odd ? lightRaysOdd[i] : lightRaysEven[i], b = odd ? lightRaysOdd[i + 1u] : lightRaysEven[i + 1u];
    LightRay r;
    r.pos = a.xy;
    r.dir = b.xyz;
    r.flux = vec3(a.zw, b.w);
    return r;
}
void storeLightRay(ivec2 t, uint light, uint j, LightRay r) {
    uint i = lightRayIndex(t, light);
    vec4 a = vec4(r.pos, r.flux.rg), b = vec4(r.dir, r.flux.b);
    if ((j & 1u) != 0u) {
        lightRaysOdd[i] = a;
        lightRaysOdd[i + 1u] = b;
    } else {
        lightRaysEven[i] = a;
        lightRaysEven[i + 1u] = b;
    }
}
bool lightRayAlive(LightRay r) { return max(r.flux.r, max(r.flux.g, r.flux.b)) > 0.0; }

struct LightSample {
    vec3 intensity;  // beam irradiance, on a surface perpendicular to the direction
    vec3 direction;
    float weight;    // how much of the footprint lies outside opaque objects
    // The mean resultant length of the directions of the rays that landed in the texels looked
    // up, 1 for collimated light: about 1 - s^2/2 for an angular spread s (rays meeting near a
    // focus from many directions, beams crossing).
    float coherence;
};

// The medium a light texel lies in, as light_resolve.comp and light_init.comp store it in the
// direction's w (the owning object + 1; 0 outside every object).
float texelMedium(int o) { return float(o + 1); }
const int ANY_MEDIUM = -2;

// Bilinear lookup on plane `plane` that ignores texels inside opaque objects (their validity,
// alpha, is 0), so that light next to a receiver is not darkened by the receiver's inside, and,
// where `medium` is not ANY_MEDIUM, texels in other media than `medium`: the light just outside
// a glass surface is not mixed with the light already refracted inside it (and the reverse),
// which would turn the direction of a sharp highlight. Where no texel around lies in `medium`
// (glass thinner than a texel) all the valid texels count. Outside the grid lies outside the
// bounds, where the light arrives unobstructed.
LightSample lookupLight(vec2 f, uint light, uint plane, int medium) {
    vec2 b = floor(f);
    vec2 w = f - b;
    ivec2 base = ivec2(b);
    int layer = lightLayer(light, plane);
    vec3 sumI[2] = vec3[2](vec3(0.0), vec3(0.0)), sumD[2] = vec3[2](vec3(0.0), vec3(0.0));
    float sumW[2] = float[2](0.0, 0.0), sumC[2] = float[2](0.0, 0.0);
    for (int k = 0; k < 4; ++k) {
        ivec2 o = ivec2(k & 1, k >> 1);
        ivec2 t = base + o;
        float bw = (o.x == 1 ? w.x : 1.0 - w.x) * (o.y == 1 ? w.y : 1.0 - w.y);
        vec4 I, D;
        if (!inLightGrid(t)) {
            I = vec4(frame.lights[light].irradiance.rgb, 1.0);
            D = vec4(frame.lights[light].direction.xyz, texelMedium(-1));
        } else {
            I = imageLoad(lightIntensity, ivec3(t, layer));
            D = imageLoad(lightDirection, ivec3(t, layer));
        }
        float vw = bw * I.a;
        // Set 0: every valid texel; set 1: those in `medium`.
        for (int set = 0; set < 2; ++set) {
            if (set == 1 && (medium == ANY_MEDIUM || D.w != texelMedium(medium))) continue;
            sumI[set] += vw * I.rgb;
            sumD[set] += vw * D.xyz;
            sumC[set] += vw * length(D.xyz);
            sumW[set] += vw;
        }
    }
    int set = sumW[1] > 1e-6 ? 1 : 0;
    LightSample s;
    s.weight = sumW[set];
    s.coherence = 1.0;
    if (sumW[set] > 1e-6) {
        s.intensity = sumI[set] / sumW[set];
        s.direction = length(sumD[set]) > 0.0 ? normalize(sumD[set]) : frame.lights[light].direction.xyz;
        s.coherence = min(sumC[set] / sumW[set], 1.0);  // the texels keep their coherence as their direction's length
    } else {
        s.intensity = vec3(0.0);
        s.direction = frame.lights[light].direction.xyz;
    }
    return s;
}

// The lookup filtered by four bilinear taps at (+-width/2, +-width/2) texels: for width 1 this
// is exactly the 3x3 tent [1 2 1] x [1 2 1] / 16 (width 0: one bilinear lookup). This is the
// paper's filter kernel: it softens shadows and caustics by about `width` texels.
LightSample filteredLight(vec2 f, uint light, uint plane, float width, int medium) {
    if (width <= 0.0) return lookupLight(f, light, plane, medium);
    vec3 sumI = vec3(0.0), sumD = vec3(0.0);
    float sumW = 0.0, sumC = 0.0;
    for (int k = 0; k < 4; ++k) {
        vec2 offset = 0.5 * width * vec2((k & 1) == 0 ? -1.0 : 1.0, (k & 2) == 0 ? -1.0 : 1.0);
        LightSample s = lookupLight(f + offset, light, plane, medium);
        sumI += s.weight * s.intensity;
        sumD += s.weight * s.direction;
        sumC += s.weight * s.coherence;
        sumW += s.weight;
    }
    LightSample r;
    r.weight = 0.25 * sumW;
    r.intensity = sumW > 1e-6 ? sumI / sumW : vec3(0.0);
    r.direction = length(sumD) > 0.0 ? normalize(sumD) : frame.lights[light].direction.xyz;
    r.coherence = sumW > 1e-6 ? sumC / sumW : 1.0;
    return r;
}

// The light arriving at point p (between plane j-1 and plane j) from plane j-1: p is traced back
// along the local light direction onto plane j-1 and looked up there. With the forward (splat)
// transport the filter is applied here, once, rather than on every plane.
LightSample lightAt(vec3 p, uint light, uint j, int medium) {
    uint plane = j - 1u;
    float back = depthOf(p) - planeDepth(plane);
    LightSample s = lookupLight(lightTexelCoord(p, plane, light), light, plane, medium);
    for (int it = 0; it < 2; ++it) {
        float df = max(dot(s.direction, frame.forward.xyz), 1e-3);
        vec2 f = lightTexelCoord(p - s.direction * (back / df), plane, light);
        s = frame.transport == float(LIGHT_SPLAT) && it == 1 ? filteredLight(f, light, plane, frame.filterWidth, medium)
                                                           : lookupLight(f, light, plane, medium);
    }
    return s;
}

#endif
