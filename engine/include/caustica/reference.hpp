// The physically based reference renderer: slow, unbiased where docs/reference.md says so, and
// converging to the image of the same scene physics the sweep approximates (same scene model,
// same F', same Fresnel, GGX and Schlick receiver BRDFs, same units), so that the sweep's error
// can be measured.
//
//   vk::Context context({.validate = false});
//   ReferenceRenderer reference(context);
//   ReferenceOptions options;
//   options.spp = 64;
//   ImageRGBA image = reference.render(scene, options);
//
// Three estimators run on the GPU, pass after pass: camera paths with next-event estimation to
// the lights (through unoccluded shadow rays only) and BRDF sampling (which finds the
// environment); light tracing from the directional lights through specular interfaces, splatted
// into the pixels it reaches from receivers; and photon density estimation at the points camera
// paths reach through glass. Every light path is counted by exactly one of them.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>

#include <caustica/dsl/scene.hpp>
#include <caustica/image.hpp>

namespace caustica {

namespace vk {
class Context;
}

// Changes whenever the estimators change what a render converges to (a new class of paths, a
// fixed weight): caches of converged references key on it.
inline constexpr int kReferenceVersion = 3;

struct ReferenceProgress {
    int passes = 0;              // complete passes (samples per pixel) so far
    int targetPasses = 0;        // the spp asked for; 0 when running for a time
    double elapsedSeconds = 0.0;
    double estimatedSeconds = 0.0;  // estimated total time of the render
    std::uint64_t cameraPaths = 0;
    std::uint64_t lightPaths = 0;
    std::uint64_t submissions = 0;
};

struct ReferenceOptions {
    // Passes to run: each pass traces one camera path per pixel and `lightPathsPerPixel` light
    // paths per pixel. When `timeSeconds` > 0 the render runs for that long instead (and `spp`,
    // when > 0, still caps the passes).
    int spp = 16;
    double timeSeconds = 0.0;
    std::uint64_t seed = 1;
    // Image size; 0 takes the scene's render.width / render.height.
    int width = 0;
    int height = 0;
    double lightPathsPerPixel = 1.0;
    // Photon density estimation for the light seen through glass (light -> glass -> receiver ->
    // glass -> eye, and the highlight on an inner face of light that came in through glass): the
    // gather radius of the first pass, in pixels at the distance of the bounds' centre; it shrinks
    // as pass^(-1/6). 0 turns it off (those pixels then lack that light, see lastCoverage()).
    double photonRadius = 3.0;
    int maxDepth = 16;          // interactions per path
    int rouletteDepth = 4;      // Russian roulette from this depth on
    // Width of the smallest interval the ray-surface search splits down to, and the offset of
    // new rays from a surface, as fractions of the bounds' diagonal. Features thinner than
    // searchLeaf * diagonal can be missed.
    double searchLeaf = 1e-5;
    double surfaceOffset = 1e-5;
    // Target wall time of one submission (each is one dispatch): the work per submission adapts.
    double submissionTargetMs = 100.0;
    // Estimators, for tests and for measuring them separately.
    bool cameraPass = true;
    bool lightPass = true;
    // Light paths splat direct light too and camera paths skip the next-event estimation to the
    // lights: the same image by light tracing alone (tests of the light pass's pixel weights).
    bool lightTraceDirect = false;
    // Called after every submission.
    std::function<void(const ReferenceProgress&)> progress;
    // Set to stop: the submission in flight finishes and what has been accumulated is returned.
    const std::atomic<bool>* cancel = nullptr;
};

struct ReferenceStats {
    int passes = 0;              // complete passes
    std::uint64_t cameraPaths = 0;
    std::uint64_t lightPaths = 0;
    std::uint64_t submissions = 0;
    double seconds = 0.0;
    bool cancelled = false;
};

class ReferenceRenderer {
public:
    explicit ReferenceRenderer(vk::Context& context);
    ~ReferenceRenderer();
    ReferenceRenderer(const ReferenceRenderer&) = delete;
    ReferenceRenderer& operator=(const ReferenceRenderer&) = delete;

    // Linear radiance, row 0 = top row, alpha 1. Throws std::invalid_argument for scenes the
    // reference cannot evaluate (a shape with more than 16 perturbations, a too deep tree) and
    // vk::VulkanError for device failures.
    ImageRGBA render(const Scene& scene, const ReferenceOptions& options = {});

    const ReferenceStats& lastStats() const noexcept { return stats_; }

    // Of the last render, per pixel (grey): the fraction of camera samples that the estimators
    // cover completely. With density estimation a sample is incomplete only when, before its
    // first receiver, it met more interfaces from inside a medium than the visible points per
    // pixel allow (the lights' highlight there is not estimated); without it, also when it reached its first receiver through glass or
    // inside a medium (the caustics seen through glass, docs/reference.md class (c)).
    // `caustica compare --mask` takes it as a mask of the pixels the reference covers. Zero where
    // the camera pass did not run.
    const ImageRGBA& lastCoverage() const noexcept { return coverage_; }

private:
    struct Impl;
    vk::Context* context_;
    std::unique_ptr<Impl> impl_;
    ReferenceStats stats_;
    ImageRGBA coverage_;
};

}  // namespace caustica
