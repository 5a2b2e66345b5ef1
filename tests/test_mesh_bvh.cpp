// The meshes' bounding volume hierarchy (buildMeshBvh, Embree's builder): its layout checked
// against what a shader's stack traversal relies on (depth first, leaves of at most
// kMaxBvhLeafTriangles, boxes that hold their contents), and a traversal written here, as a
// shader would (nearer child first, the farther on a small stack), finding exactly the hits a loop
// over every triangle finds.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <limits>
#include <ostream>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <fmt/format.h>

#include <caustica/mesh_bvh.hpp>

#include "param_test.hpp"

using namespace caustica;

namespace {

using Triangle = std::array<glm::vec3, 3>;
constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr std::uint32_t kNoTriangle = std::numeric_limits<std::uint32_t>::max();

// `count` triangles around random centres in [-1, 1]³, their sizes spread over a factor of ten
// around the spacing of the centres, their orientations random.
std::vector<Triangle> randomSoup(std::size_t count, std::uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> unit(-1.0f, 1.0f), scale(0.2f, 2.0f);
    const float spacing = 2.0f / std::cbrt(float(count));
    std::vector<Triangle> soup(count);
    for (Triangle& t : soup) {
        const glm::vec3 centre(unit(rng), unit(rng), unit(rng));
        const float size = spacing * scale(rng);
        for (glm::vec3& p : t) p = centre + size * glm::vec3(unit(rng), unit(rng), unit(rng));
    }
    return soup;
}

// What a builder and a traversal may stumble over: many copies of one triangle (one centroid for
// all), triangles that are points or segments (no area, boxes without volume), a point at the
// origin, and grids of triangles in axis planes (boxes of no thickness) sharing their edges,
// among a few ordinary ones.
std::vector<Triangle> degenerateSoup() {
    std::vector<Triangle> soup;
    const Triangle one{glm::vec3(0.1f, 0.2f, 0.3f), glm::vec3(0.6f, 0.25f, 0.35f), glm::vec3(0.2f, 0.7f, 0.1f)};
    for (int i = 0; i < 64; ++i) soup.push_back(one);
    for (int i = 0; i < 16; ++i) {
        const glm::vec3 p(0.05f * float(i) - 0.4f, 0.3f, -0.2f);
        soup.push_back({p, p, p});                                                   // a point
        soup.push_back({p, p + glm::vec3(0.1f, 0.05f, 0.0f), p + glm::vec3(0.2f, 0.1f, 0.0f)});  // a segment
    }
    soup.push_back({glm::vec3(0.0f), glm::vec3(0.0f), glm::vec3(0.0f)});
    for (int axis = 0; axis < 3; ++axis) {
        const int u = (axis + 1) % 3, v = (axis + 2) % 3;
        for (int i = 0; i < 6; ++i) {
            for (int j = 0; j < 6; ++j) {
                glm::vec3 corner[4];
                for (int k = 0; k < 4; ++k) {
                    corner[k][axis] = axis == 2 ? 0.0f : -0.5f + 0.5f * float(axis);
                    corner[k][u] = -0.9f + 0.3f * float(i + (k & 1));
                    corner[k][v] = -0.9f + 0.3f * float(j + (k >> 1));
                }
                soup.push_back({corner[0], corner[1], corner[3]});
                soup.push_back({corner[0], corner[3], corner[2]});
            }
        }
    }
    const std::vector<Triangle> ordinary = randomSoup(40, 99);
    soup.insert(soup.end(), ordinary.begin(), ordinary.end());
    return soup;
}

struct SoupCase {
    std::string name;
    std::function<std::vector<Triangle>()> make;
};

void PrintTo(const SoupCase& c, std::ostream* out) { *out << c.name; }

std::vector<SoupCase> soupCases() {
    std::vector<SoupCase> cases;
    for (std::size_t count : {1, 2, 7, 1000, 100000})
        cases.push_back({fmt::format("Random{}", count), [count] { return randomSoup(count, 1234u + count); }});
    cases.push_back({"Degenerate", degenerateSoup});
    return cases;
}

bool finite(const glm::vec3& p) { return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z); }
bool inside(const glm::vec3& p, const glm::vec3& lo, const glm::vec3& hi) {
    return glm::all(glm::lessThanEqual(lo, p)) && glm::all(glm::lessThanEqual(p, hi));
}
bool strictlyInside(const glm::vec3& p, const glm::vec3& lo, const glm::vec3& hi) {
    return glm::all(glm::lessThan(lo, p)) && glm::all(glm::lessThan(p, hi));
}

// Walks the hierarchy from the root as its layout says and checks every node on the way; counts
// what it saw.
class StructureCheck {
public:
    StructureCheck(const MeshBvh& bvh, const std::vector<Triangle>& soup)
        : bvh_(bvh), soup_(soup), covered_(bvh.triangleOrder.size(), 0) {}

    // The index after the subtree of node `i` (depth first: the next node of its parent).
    std::uint32_t walk(std::uint32_t i, std::uint32_t depth) {
        if (i >= bvh_.nodes.size()) {
            ADD_FAILURE() << "node " << i << " is past the " << bvh_.nodes.size() << " nodes";
            return std::uint32_t(bvh_.nodes.size());
        }
        maxDepth = std::max(maxDepth, depth);
        const gpu::GpuBvhNode& n = bvh_.nodes[i];
        EXPECT_TRUE(finite(n.boxMin) && finite(n.boxMax)) << "node " << i;
        EXPECT_TRUE(glm::all(glm::lessThanEqual(n.boxMin, n.boxMax))) << "node " << i;
        if (n.count > 0) {
            ++leaves;
            EXPECT_LE(n.count, kMaxBvhLeafTriangles) << "leaf " << i;
            if (std::uint64_t(n.first) + n.count > covered_.size()) {
                ADD_FAILURE() << "leaf " << i << " holds triangles past the " << covered_.size() << " packed ones";
                return i + 1;
            }
            for (std::uint32_t k = n.first; k < n.first + n.count; ++k) {
                ++covered_[k];
                for (const glm::vec3& p : soup_.at(bvh_.triangleOrder[k]))
                    EXPECT_TRUE(strictlyInside(p, n.boxMin, n.boxMax)) << "leaf " << i << ", packed triangle " << k;
            }
            return i + 1;
        }
        // An inner node: its first child follows it, its second follows the first's subtree.
        const std::uint32_t afterFirst = walk(i + 1, depth + 1);
        EXPECT_EQ(n.first, afterFirst) << "the second child of node " << i;
        for (std::uint32_t child : {i + 1, n.first}) {
            if (child >= bvh_.nodes.size()) continue;
            const gpu::GpuBvhNode& c = bvh_.nodes[child];
            EXPECT_TRUE(inside(c.boxMin, n.boxMin, n.boxMax) && inside(c.boxMax, n.boxMin, n.boxMax))
                << "node " << child << " sticks out of its parent " << i;
        }
        return walk(n.first, depth + 1);
    }

    // Every packed triangle in exactly one leaf.
    bool everyPackedTriangleOnce() const {
        return std::all_of(covered_.begin(), covered_.end(), [](int c) { return c == 1; });
    }

    std::size_t leaves = 0;
    std::uint32_t maxDepth = 0;

private:
    const MeshBvh& bvh_;
    const std::vector<Triangle>& soup_;
    std::vector<int> covered_;
};

void expectWellFormed(const MeshBvh& bvh, const std::vector<Triangle>& soup) {
    ASSERT_EQ(bvh.triangleOrder.size(), soup.size());
    std::vector<int> seen(soup.size(), 0);
    for (std::uint32_t t : bvh.triangleOrder) {
        ASSERT_LT(t, soup.size());
        ++seen[t];
    }
    EXPECT_TRUE(std::all_of(seen.begin(), seen.end(), [](int c) { return c == 1; }))
        << "an input triangle is missing from triangleOrder or there twice";
    if (soup.empty()) {
        EXPECT_TRUE(bvh.nodes.empty());
        return;
    }
    ASSERT_FALSE(bvh.nodes.empty());
    StructureCheck check(bvh, soup);
    EXPECT_EQ(check.walk(0, 1), bvh.nodes.size()) << "nodes the walk from the root does not reach";
    EXPECT_TRUE(check.everyPackedTriangleOnce());
    EXPECT_EQ(bvh.nodes.size(), 2 * check.leaves - 1);
    EXPECT_EQ(check.maxDepth, bvh.depth);
    EXPECT_LE(bvh.depth, kMaxBvhDepth);
}

struct Ray {
    glm::vec3 origin, direction;
    float tMin = 0.0f, tMax = kInf;
};

struct Hit {
    double t = kInf;
    std::uint32_t triangle = kNoTriangle;  // the input triangle
    bool operator==(const Hit&) const = default;
};

// Möller-Trumbore on the triangle p0, p0 + e1, p0 + e2 with e1, e2 rounded to float as a
// GpuTriangle holds them, computed in double: a hit is where the ray meets that triangle (in float,
// a sliver's determinant is rounding noise, and the hits it reports may lie anywhere along the
// ray), so that the hits a traversal must not lose lie in the triangle. The boxes are tested in
// float, as a shader tests them.
bool intersect(const Ray& ray, const Triangle& tri, double& t) {
    const glm::dvec3 p0(tri[0]), e1(tri[1] - tri[0]), e2(tri[2] - tri[0]);
    const glm::dvec3 d(ray.direction);
    const glm::dvec3 p = glm::cross(d, e2);
    const double det = glm::dot(e1, p);
    if (det == 0.0) return false;  // parallel to the ray, or no area
    const double inv = 1.0 / det;
    const glm::dvec3 s = glm::dvec3(ray.origin) - p0;
    const double u = glm::dot(s, p) * inv;
    if (!(u >= 0.0 && u <= 1.0)) return false;
    const glm::dvec3 q = glm::cross(s, e1);
    const double v = glm::dot(d, q) * inv;
    if (!(v >= 0.0 && u + v <= 1.0)) return false;
    t = glm::dot(e2, q) * inv;
    return std::isfinite(t);
}

// Triangle `index` hit at `t` within (tMin, best.t], the lower index winning a tie, so that the
// closest hit does not depend on the order the triangles are tested in.
void consider(const Ray& ray, const Triangle& tri, std::uint32_t index, Hit& best) {
    double t = 0.0;
    if (!intersect(ray, tri, t)) return;
    if (t > ray.tMin && (t < best.t || (t == best.t && index < best.triangle))) best = {t, index};
}

Hit bruteForce(const Ray& ray, const std::vector<Triangle>& soup) {
    Hit best{ray.tMax, kNoTriangle};
    for (std::uint32_t i = 0; i < soup.size(); ++i) consider(ray, soup[i], i, best);
    return best.triangle == kNoTriangle ? Hit{} : best;
}

// The least float not below t.
float roundedUp(double t) {
    const float f = float(t);
    return double(f) < t ? std::nextafter(f, kInf) : f;
}

// Where the ray enters the node's box within [tMin, tFar], or infinity where it misses it. The
// exit is widened by 2γ₃ (Ize, "Robust BVH Ray Traversal", 2013) against the rounding of the slab
// distances; a slab the ray runs in (0 · ∞) constrains nothing.
float entry(const gpu::GpuBvhNode& node, const Ray& ray, const glm::vec3& invDirection, float tFar) {
    float tNear = ray.tMin;
    for (int a = 0; a < 3; ++a) {
        float t0 = (node.boxMin[a] - ray.origin[a]) * invDirection[a];
        float t1 = (node.boxMax[a] - ray.origin[a]) * invDirection[a];
        if (t0 > t1) std::swap(t0, t1);
        if (t0 > tNear) tNear = t0;
        if (t1 < tFar) tFar = t1;
    }
    constexpr float u = 0x1p-24f, gamma3 = 3.0f * u / (1.0f - 3.0f * u);
    return tNear <= tFar * (1.0f + 2.0f * gamma3) ? tNear : kInf;
}

// The closest hit as a shader finds it: from the root, into the nearer child, the farther one
// pushed with where the ray enters it, popped only while it is no farther than the best hit.
// Fails the test (and returns no hit) where the stack of kMaxBvhDepth - 1 entries overflows.
Hit traverse(const Ray& ray, const MeshBvh& bvh, const std::vector<Triangle>& soup) {
    Hit best{ray.tMax, kNoTriangle};
    if (bvh.nodes.empty()) return {};
    const glm::vec3 inv = 1.0f / ray.direction;
    struct Entry {
        std::uint32_t node;
        float t;
    };
    std::array<Entry, kMaxBvhDepth - 1> stack;
    std::size_t size = 0;
    std::uint32_t node = 0;
    if (entry(bvh.nodes[0], ray, inv, roundedUp(best.t)) == kInf) return {};
    for (;;) {
        const gpu::GpuBvhNode& n = bvh.nodes[node];
        bool descend = false;
        if (n.count > 0) {
            for (std::uint32_t k = n.first; k < n.first + n.count; ++k)
                consider(ray, soup[bvh.triangleOrder[k]], bvh.triangleOrder[k], best);
        } else {
            std::uint32_t a = node + 1, b = n.first;
            const float tFar = roundedUp(best.t);
            float ta = entry(bvh.nodes[a], ray, inv, tFar), tb = entry(bvh.nodes[b], ray, inv, tFar);
            if (tb < ta) {
                std::swap(a, b);
                std::swap(ta, tb);
            }
            if (ta != kInf) {
                if (tb != kInf) {
                    if (size == stack.size()) {
                        ADD_FAILURE() << "the traversal's stack of " << stack.size() << " entries overflowed";
                        return {};
                    }
                    stack[size++] = {b, tb};
                }
                node = a;
                descend = true;
            }
        }
        if (descend) continue;
        while (size > 0 && stack[size - 1].t > best.t) --size;
        if (size == 0) break;
        node = stack[--size].node;
    }
    return best.triangle == kNoTriangle ? Hit{} : best;
}

// Rays through the soup: half of them aimed at a random point of a random triangle, the rest in
// random directions; origins around and among the triangles, some rays with a tMin past their
// origin or a finite tMax; some along the axes (the slabs they run in divide 0 by 0).
std::vector<Ray> randomRays(const std::vector<Triangle>& soup, std::size_t count, std::uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> unit(-1.0f, 1.0f), share(0.0f, 1.0f);
    std::uniform_int_distribution<std::size_t> pick(0, soup.size() - 1);
    std::normal_distribution<float> normal;
    std::vector<Ray> rays(count);
    for (std::size_t i = 0; i < count; ++i) {
        Ray& r = rays[i];
        r.origin = 1.6f * glm::vec3(unit(rng), unit(rng), unit(rng));
        if (i % 2 == 0) {
            const Triangle& t = soup[pick(rng)];
            float a = share(rng), b = share(rng);
            if (a + b > 1.0f) a = 1.0f - a, b = 1.0f - b;
            r.direction = t[0] + a * (t[1] - t[0]) + b * (t[2] - t[0]) - r.origin;
            if (glm::length(r.direction) == 0.0f) r.direction = glm::vec3(0.0f, 0.0f, 1.0f);
        } else if (i % 10 == 1) {
            r.direction = glm::vec3(0.0f);
            r.direction[i / 10 % 3] = i / 30 % 2 ? 1.0f : -1.0f;
        } else {
            r.direction = glm::vec3(normal(rng), normal(rng), normal(rng));
        }
        r.direction = glm::normalize(r.direction);
        if (i % 7 == 3) r.tMin = 0.5f * share(rng);
        if (i % 5 == 2) r.tMax = 3.0f * share(rng);
    }
    return rays;
}

class Soup : public ::testing::TestWithParam<SoupCase> {};

}  // namespace

TEST_P(Soup, LayoutHoldsWhatTheTraversalNeeds) {
    const std::vector<Triangle> soup = GetParam().make();
    const MeshBvh bvh = buildMeshBvh(soup);
    expectWellFormed(bvh, soup);
    EXPECT_GE(bvh.buildSeconds, 0.0);
}

TEST_P(Soup, TraversalFindsTheHitsOfALoopOverEveryTriangle) {
    const std::vector<Triangle> soup = GetParam().make();
    const MeshBvh bvh = buildMeshBvh(soup);
    ASSERT_EQ(bvh.triangleOrder.size(), soup.size());
    const std::vector<Ray> rays = randomRays(soup, 2000, 7);
    std::size_t hits = 0, mismatches = 0;
    for (std::size_t i = 0; i < rays.size(); ++i) {
        const Hit expected = bruteForce(rays[i], soup), found = traverse(rays[i], bvh, soup);
        hits += expected.triangle != kNoTriangle;
        if (!(found == expected) && ++mismatches <= 5)
            ADD_FAILURE() << "ray " << i << ": the traversal hits triangle " << found.triangle << " at "
                          << found.t << ", the loop triangle " << expected.triangle << " at " << expected.t;
    }
    EXPECT_EQ(mismatches, 0u);
    EXPECT_GE(hits, rays.size() / 5) << "too few rays hit anything to tell";
}

INSTANTIATE_TEST_SUITE_P(MeshBvh, Soup, ::testing::ValuesIn(soupCases()), test::NamedCase());

TEST(MeshBvh, NoTrianglesGiveAnEmptyHierarchy) {
    const MeshBvh bvh = buildMeshBvh({});
    EXPECT_TRUE(bvh.nodes.empty());
    EXPECT_TRUE(bvh.triangleOrder.empty());
    EXPECT_EQ(bvh.depth, 0u);
}

TEST(MeshBvh, OneTriangleIsOneLeaf) {
    const std::vector<Triangle> soup = randomSoup(1, 5);
    const MeshBvh bvh = buildMeshBvh(soup);
    ASSERT_EQ(bvh.nodes.size(), 1u);
    EXPECT_EQ(bvh.nodes[0].first, 0u);
    EXPECT_EQ(bvh.nodes[0].count, 1u);
    EXPECT_EQ(bvh.triangleOrder, std::vector<std::uint32_t>{0});
    EXPECT_EQ(bvh.depth, 1u);
}

TEST(MeshBvh, AVertexThatIsNotFiniteIsRefused) {
    for (float bad : {std::numeric_limits<float>::quiet_NaN(), kInf, -kInf}) {
        std::vector<Triangle> soup = randomSoup(10, 3);
        soup[6][2].y = bad;
        try {
            buildMeshBvh(soup);
            ADD_FAILURE() << "a vertex of " << bad << " was taken";
        } catch (const std::runtime_error& e) {
            EXPECT_NE(std::string(e.what()).find("mesh triangle 6 has a vertex that is not finite"), std::string::npos)
                << e.what();
        }
    }
}

TEST(MeshBvh, ProgressIsReportedAndCancelsTheBuild) {
    const std::vector<Triangle> soup = randomSoup(100000, 11);
    double most = 0.0;
    int calls = 0;
    const MeshBvh bvh = buildMeshBvh(soup, [&](double done) {
        EXPECT_TRUE(done >= 0.0 && done <= 1.0) << done;
        most = std::max(most, done);
        ++calls;
        return true;
    });
    EXPECT_GT(calls, 1);
    EXPECT_GT(most, 0.5);
    EXPECT_EQ(bvh.triangleOrder.size(), soup.size());
    try {
        buildMeshBvh(soup, [](double) { return false; });
        ADD_FAILURE() << "a cancelled build returned";
    } catch (const std::runtime_error& e) {
        EXPECT_NE(std::string(e.what()).find("Embree"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("RTC_ERROR_CANCELLED"), std::string::npos) << e.what();
    }
}

// The build time the documentation gives (docs/method.md, "Meshes: the hierarchy"), not a test
// of it: run with --gtest_also_run_disabled_tests --gtest_filter='MeshBvh.DISABLED_*'.
TEST(MeshBvh, DISABLED_BuildTimeOfAMillionTriangles) {
    const std::vector<Triangle> soup = randomSoup(1000000, 2026);
    for (int run = 0; run < 3; ++run) {
        const MeshBvh bvh = buildMeshBvh(soup);
        std::printf("1000000 triangles: %zu nodes, depth %u, built in %.3f s\n", bvh.nodes.size(), bvh.depth,
                    bvh.buildSeconds);
        if (run == 0) expectWellFormed(bvh, soup);
    }
}
