// The shading models, written once for the shaders (scene.glsl includes them for every pass that
// shades) and the C++ engine (caustica::shading, in double precision: the forms the shaders are
// checked against): Fresnel reflectance of a dielectric interface, the Cook-Torrance highlight of
// glass and the receivers' Schlick BRDF. The types are caustica_math.h's.
#ifndef CAUSTICA_SHADING_H
#define CAUSTICA_SHADING_H

#include "caustica_math.h"

CAUSTICA_SHARED_BEGIN(shading)

CAUSTICA_SHARED_CONST real PI = 3.14159265358979323846;

// Unpolarised Fresnel reflectance of a dielectric interface (1 at total internal reflection).
CAUSTICA_SHARED_FN real fresnelDielectric(real cosI, real etaI, real etaT) {
    cosI = clamp(cosI, 0.0, 1.0);
    real sinT2 = (etaI / etaT) * (etaI / etaT) * (1.0 - cosI * cosI);
    if (sinT2 >= 1.0) return 1.0;
    real cosT = sqrt(1.0 - sinT2);
    real rs = (etaI * cosI - etaT * cosT) / (etaI * cosI + etaT * cosT);
    real rp = (etaT * cosI - etaI * cosT) / (etaT * cosI + etaI * cosT);
    return 0.5 * (rs * rs + rp * rp);
}

// GGX (Trowbridge-Reitz) distribution, alpha = roughness.
CAUSTICA_SHARED_FN real ggx(real nh, real alpha) {
    real a2 = alpha * alpha;
    real d = nh * nh * (a2 - 1.0) + 1.0;
    return a2 / (PI * d * d);
}

// Smith-Schlick masking for GGX.
CAUSTICA_SHARED_FN real smithG1(real nx, real alpha) {
    real k = alpha * 0.5;
    return nx / (nx * (1.0 - k) + k);
}

// Cook-Torrance specular BRDF of a dielectric interface (times cos), without the light.
CAUSTICA_SHARED_FN real cookTorrance(real3 n, real3 v, real3 l, real alpha, real etaI, real etaT) {
    real nl = dot(n, l), nv = dot(n, v);
    if (nl <= 0.0 || nv <= 0.0) return 0.0;
    real3 h = normalize(l + v);
    real f = fresnelDielectric(dot(v, h), etaI, etaT);
    alpha = max(alpha, 1e-3);
    return f * ggx(max(dot(n, h), 0.0), alpha) * smithG1(nl, alpha) * smithG1(nv, alpha) / (4.0 * nv);
}

// Schlick's distribution Z(t) = r / (pi (1 + r t^2 - t^2)^2): r = 1 uniform, r -> 0 a mirror.
CAUSTICA_SHARED_FN real schlickZ(real t, real r) {
    real d = 1.0 + r * t * t - t * t;
    return r / (PI * d * d);
}

// Receiver: albedo * [ s/pi + (1 - s) Z(n.h; s) G / (4 n.l n.v) ] times n.l, s = Schlick parameter.
CAUSTICA_SHARED_FN real3 receiverBrdfCos(real3 albedo, real s, real3 n, real3 v, real3 l) {
    real nl = dot(n, l), nv = dot(n, v);
    if (nl <= 0.0 || nv <= 0.0) return real3(0.0);
    real3 h = normalize(l + v);
    real r = max(s, 1e-3);
    real glossy = schlickZ(max(dot(n, h), 0.0), r) * smithG1(nl, r) * smithG1(nv, r) / (4.0 * nl * nv);
    return albedo * (s / PI + (1.0 - s) * glossy) * nl;
}

CAUSTICA_SHARED_END

#endif  // CAUSTICA_SHADING_H
