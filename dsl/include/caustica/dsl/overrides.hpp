// `--set PATH=VALUE` overrides of scene values, applied to the syntax tree before validation so
// that an overridden value passes the same checks, with the same messages, as one in the file.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "caustica/dsl/ast.hpp"
#include "caustica/dsl/diagnostics.hpp"
#include "caustica/dsl/parser.hpp"
#include "caustica/dsl/scene.hpp"

namespace caustica {

// One override: where it goes, its value, and how the user wrote it (messages start with `label`).
//
// Paths (docs/scene-language.md, "Overrides"):
//   KEY                          a render key (width, height, slices, ...), as render.KEY
//   render.KEY  camera.KEY  environment.KEY  bounds.KEY   (the block is added when the file has none)
//   light.N.KEY                  the N-th light statement (0 the first); light.KEY when there is one
//   material.NAME.KEY
//   object.NAME.material         object.NAME.translate|rotate|scale (the object's own transform)
//   object.NAME.shape[.N].KEY    shape N in depth-first order (optional when the object has one
//                                shape): a shape parameter or its own translate|rotate|scale
//   object.NAME.shape[.N].perturb.K        the K-th perturbation's form factor
//   object.NAME.shape[.N].perturb.K.KEY    a parameter of the K-th perturbing shape
//   mesh.NAME.material           mesh.NAME.translate|rotate|scale (the mesh's own transform)
// Values: numbers separated by commas or spaces (`0,2,3`, `"0 2 3"`), or one name.
struct Override {
    std::string path;
    std::optional<std::string> value;  // nothing: the argument had no '='
    std::string label;                 // "--set camera.fov=30", "--width 64"
};

// "PATH=VALUE" as typed after --set.
Override setArgument(const std::string& assignment);

// Applies the overrides in order. Returns an error (located at the override's label, no line) for
// each that names no value in the tree, listing what is valid there; the others are applied. The
// values themselves are checked by buildScene, which reports them at the same label.
std::vector<Diagnostic> applyOverrides(SyntaxTree& tree, const std::vector<Override>& overrides);

// loadSceneFile with overrides: the file's diagnostics, then the overrides' (unless the file did not
// parse). `edited`, when given, receives the syntax tree with the overrides applied.
LoadResult loadSceneFile(const std::string& path, const std::vector<Override>& overrides, SyntaxTree* edited = nullptr);
LoadResult parseSceneText(std::string_view text, const std::string& filename, const std::vector<Override>& overrides,
                          SyntaxTree* edited = nullptr);

// The render keys: width, height, slices, filter, light_scale, max_gain, gather, deposits, quality
// (a name: auto or fixed), error, budget.
const std::vector<std::string>& overrideKeys();

// Render keys set directly on a validated scene model (the programs' own size choices, tests).
// Throws std::invalid_argument naming the key and the allowed range when the key is unknown or the
// value is not a number in range; `scene` is unchanged then.
void applyOverride(Scene& scene, const std::string& key, const std::string& value);
// "key=value" form.
void applyOverride(Scene& scene, const std::string& assignment);

}  // namespace caustica
