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

// Reflectance of a metal mirror whose reflectance at normal incidence is f0 (per channel), by
// Schlick's approximation: f0 + (1 - f0) (1 - cos)^5, 1 at grazing incidence.
CAUSTICA_SHARED_FN real3 metalReflectance(real3 f0, real cosI) {
    real m = 1.0 - clamp(cosI, 0.0, 1.0);
    real m2 = m * m;
    return f0 + (real3(1.0) - f0) * (m2 * m2 * m);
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

// ---- Layered receivers (docs/method.md, "Layered receivers (eq. 5-7)") -------------------------
// A receiver under a smooth-on-average dielectric coat of index `coat` (relative to the outside):
// the coat reflects its Cook-Torrance highlight (the material's roughness) and transmits
// E = (1 - F(a_i)) (1 - F(a_o)) (eq. 5) to the layer below, a diffuse albedo (eq. 6, the plastic) or
// a scattering medium of single-scattering albedo `albedo` (eq. 7, subsurface). coat <= 1: no coat.

// The diffuse Fresnel reflectance met by light inside a coat of relative index eta > 1 (the
// fraction of a uniform inner radiance the coat reflects back down): by reciprocity
// 1 - (1 - F_ext) / eta^2, F_ext = integral_0^1 F(mu) 2 mu dmu the coat's reflectance of uniform
// outside light, a 4-point Gauss-Legendre quadrature (smooth outside: no total reflection).
CAUSTICA_SHARED_FN real diffuseFresnelInside(real eta) {
    real outside = 0.0;
    for (int k = 0; k < 4; ++k) {
        real node = k == 0 ? -0.8611363115940526 : k == 1 ? -0.3399810435848563 : k == 2 ? 0.3399810435848563 : 0.8611363115940526;
        real w = k == 0 || k == 3 ? 0.3478548451374538 : 0.6521451548625461;
        real mu = 0.5 + 0.5 * node;
        outside += 0.5 * w * 2.0 * mu * fresnelDielectric(mu, 1.0, eta);
    }
    return 1.0 - (1.0 - outside) / (eta * eta);
}

// cos of the angle refracted into the coat for cos c outside.
CAUSTICA_SHARED_FN real refractedCos(real c, real eta) {
    return sqrt(max(1.0 - (1.0 - c * c) / (eta * eta), 0.0));
}

// Jensen's total diffuse reflectance of the dipole, R_d(a), for a medium under a coat of diffuse
// Fresnel reflectance fdr (from inside).
CAUSTICA_SHARED_FN real dipoleReflectance(real a, real fdr) {
    real bigA = (1.0 + fdr) / (1.0 - fdr);
    real s = sqrt(3.0 * max(1.0 - a, 0.0));
    return 0.5 * a * (1.0 + exp(-(4.0 / 3.0) * bigA * s)) * exp(-s);
}

// The share of the single-scattering term that light entering at refracted cos c can take at most:
// (1/eta^2)/2 * integral_0^1 mu / (c + mu) dmu, an upper bound of its directional albedo.
CAUSTICA_SHARED_FN real singleScatterBound(real c, real eta) {
    c = max(c, 1e-6);
    return 0.5 / (eta * eta) * (1.0 - c * log(1.0 + 1.0 / c));
}

// The layer below the coat (times n.l), for cosines nl, nv > 0: eq. 6 or eq. 7 as docs/method.md
// writes them (the subsurface term's multiple scattering gives up the share the single scattering
// can take, so that the two never return more than enters). Depends on the two cosines only.
CAUSTICA_SHARED_FN real3 coatedLayerCosWith(real3 albedo, real coat, bool subsurface, real fdr, real nl, real nv) {
    real e = (1.0 - fresnelDielectric(nl, 1.0, coat)) * (1.0 - fresnelDielectric(nv, 1.0, coat));
    real inv2 = 1.0 / (coat * coat);
    if (!subsurface) {
        return e * inv2 * albedo / (PI * (real3(1.0) - albedo * fdr)) * nl;
    }
    real ci = refractedCos(nl, coat), co = refractedCos(nv, coat);
    real kappa = max(singleScatterBound(ci, coat), singleScatterBound(co, coat));
    real3 single = albedo * (inv2 / (4.0 * PI * (ci + co)));
    real3 multiple = real3(dipoleReflectance(albedo.r, fdr), dipoleReflectance(albedo.g, fdr),
                           dipoleReflectance(albedo.b, fdr)) / PI;
    return e * (single + (real3(1.0) - albedo * kappa) * multiple) * nl;
}
CAUSTICA_SHARED_FN real3 coatedLayerCos(real3 albedo, real coat, bool subsurface, real nl, real nv) {
    return coatedLayerCosWith(albedo, coat, subsurface, diffuseFresnelInside(coat), nl, nv);
}

// A receiver with a coat (coat > 1) or without (today's receiverBrdfCos, s = Schlick parameter):
// coat highlight + layer, times n.l.
CAUSTICA_SHARED_FN real3 receiverLayeredBrdfCos(real3 albedo, real s, real roughness, real coat, bool subsurface,
                                                real3 n, real3 v, real3 l) {
    if (coat <= 1.0) return receiverBrdfCos(albedo, s, n, v, l);
    real nl = dot(n, l), nv = dot(n, v);
    if (nl <= 0.0 || nv <= 0.0) return real3(0.0);
    return real3(cookTorrance(n, v, l, roughness, 1.0, coat)) + coatedLayerCos(albedo, coat, subsurface, nl, nv);
}

// The receiver's directional albedo for view cos nv (integral of the BRDF times n.l over the
// hemisphere of light directions): what a constant environment of radiance 1 gives. Without a coat
// the albedo (receiverBrdfCos integrates to it). With one, the layer by an 8-point Gauss-Legendre
// quadrature over n.l (it depends on n.l and n.v only), and the coat's highlight over 8 x 4 half
// vectors spread as GGX spreads them (the integrand left, F G1 G1 v.h / (n.v n.h), is smooth).
CAUSTICA_SHARED_FN real3 receiverDirectionalAlbedo(real3 albedo, real roughness, real coat, bool subsurface, real nv) {
    if (coat <= 1.0) return albedo;
    nv = clamp(nv, 1e-4, 1.0);
    real fdr = diffuseFresnelInside(coat);
    real3 sum = real3(0.0);
    for (int k = 0; k < 8; ++k) {
        real x = k < 4 ? -1.0 : 1.0;
        int j = k < 4 ? 3 - k : k - 4;
        real node = j == 0 ? 0.1834346424956498 : j == 1 ? 0.5255324099163290 : j == 2 ? 0.7966664774136267 : 0.9602898564975363;
        real w = j == 0 ? 0.3626837833783620 : j == 1 ? 0.3137066458778873 : j == 2 ? 0.2223810344533745 : 0.1012285362903763;
        real nl = 0.5 + 0.5 * x * node;
        sum += (0.5 * w * 2.0 * PI) * coatedLayerCosWith(albedo, coat, subsurface, fdr, nl, nv);
    }
    real alpha = max(roughness, 1e-3);
    real3 v = real3(sqrt(1.0 - nv * nv), 0.0, nv);
    real highlight = 0.0;
    for (int i = 0; i < 8; ++i) {
        real u = (real(i) + 0.5) / 8.0;
        real cos2 = (1.0 - u) / (1.0 + (alpha * alpha - 1.0) * u);
        real nh = sqrt(cos2), sh = sqrt(max(1.0 - cos2, 0.0));
        for (int k = 0; k < 4; ++k) {  // half the azimuths: the lobe is symmetric about v's plane
            real phi = PI * (real(k) + 0.5) / 4.0;
            real3 h = real3(sh * cos(phi), sh * sin(phi), nh);
            real vh = dot(v, h);
            real nl = 2.0 * vh * nh - nv;  // n.l for l = reflect(-v, h)
            if (vh <= 0.0 || nl <= 0.0) continue;
            highlight += fresnelDielectric(vh, 1.0, coat) * smithG1(nl, alpha) * smithG1(nv, alpha) * vh / (nv * nh);
        }
    }
    return real3(highlight / 32.0) + sum;
}

// Participating media (paper eq. 3-4). Henyey-Greenstein's phase function of mean cosine g
// (-1 < g < 1) per steradian, of cosT the cosine between the direction light travelled in and the
// one it is scattered into; it integrates to 1 over the sphere.
CAUSTICA_SHARED_FN real henyeyGreenstein(real cosT, real g) {
    real d = 1.0 + g * g - 2.0 * g * cosT;
    return (1.0 - g * g) / (4.0 * PI * d * sqrt(d));
}

// The cosine of a direction scattered by Henyey-Greenstein's phase function, from u uniform in
// [0, 1): the inverse of its distribution of cosT (uniform where |g| is below 1e-3).
CAUSTICA_SHARED_FN real henyeyGreensteinSampleCos(real g, real u) {
    if (abs(g) < 1e-3) return 1.0 - 2.0 * u;
    real s = (1.0 - g * g) / (1.0 - g + 2.0 * g * u);
    return clamp((1.0 + g * g - s * s) / (2.0 * g), -1.0, 1.0);
}

// A direction scattered from w (unit, the direction of travel) by Henyey-Greenstein's phase
// function, from u1, u2 uniform in [0, 1): its cosine with w sampled, its azimuth uniform.
CAUSTICA_SHARED_FN real3 henyeyGreensteinSample(real3 w, real g, real u1, real u2) {
    real c = henyeyGreensteinSampleCos(g, u1);
    real s = sqrt(max(1.0 - c * c, 0.0));
    real phi = 2.0 * PI * u2;
    real3 t = normalize(cross(abs(w.x) < 0.9 ? real3(1.0, 0.0, 0.0) : real3(0.0, 1.0, 0.0), w));
    real3 b = cross(w, t);
    return (t * cos(phi) + b * sin(phi)) * s + w * c;
}

// What a homogeneous medium of extinction sigmaT lets through over a length len, integrated
// over it: the integral of exp(-sigmaT s) ds from 0 to len, (1 - e^{-sigmaT len}) / sigmaT
// (len where sigmaT len is tiny). Emission E over a segment adds E times this (eq. 3).
CAUSTICA_SHARED_FN real mediumPathIntegral(real sigmaT, real len) {
    real tau = sigmaT * len;
    if (tau < 1e-4) return len * (1.0 - 0.5 * tau);
    return (1.0 - exp(-tau)) / sigmaT;
}

CAUSTICA_SHARED_END

#endif  // CAUSTICA_SHADING_H
