// What the three scene-loader fuzz targets share: a private scratch folder per process, the
// split of one fuzz input into the files of a scene, and a check that a scene a loader accepted
// keeps the promises of the scene model. Not for: the loaders themselves (src/scene).
#pragma once
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "scene/scene.h"

namespace phongref::fuzz {

// One fuzz input may stand for several files (a glTF and its .bin, an OBJ, its MTL and its
// sidecar): they are separated by this line. It starts with '#' so that an OBJ, MTL or JSON seed
// reads the same whether or not it is split, and it is short so that libFuzzer finds it (it
// also learns it from the memmem below and from the dictionaries).
inline constexpr std::string_view kPartMarker = "\n#@file\n";

// The input cut at each kPartMarker into at most max_parts pieces (the last keeps any further
// markers as data).
std::vector<std::string_view> split_parts(std::string_view input, size_t max_parts);

// A fresh folder under $TMPDIR (else /tmp), made on first use and removed when the process exits
// normally. Every file a target writes lies in it, and the targets load with allow_outside off,
// so an input can make a loader read only the files this process put there.
const std::filesystem::path& scratch_dir();

// Writes the parts to scratch_dir()/names[i]; a name with no part is removed, so that what an
// earlier input left behind cannot change how this one loads (a crash must reproduce from its
// own file alone). Returns the full path of names[0].
std::string put_parts(const std::vector<std::string_view>& parts, const std::vector<std::string>& names);

// Aborts, naming the broken promise, when a scene a loader returned as valid breaks a promise
// of scene.h that the renderer relies on (an index out of range, a non-finite coordinate, an
// image beyond the limits): such a scene would crash or misrender later, far from its cause.
void check_scene(const Scene& scene, const char* loader);

// With PHONGREF_FUZZ_VERBOSE set in the environment, prints what the loader made of the input
// (its error line, or "loaded"): to see whether a seed reaches past the first check. Silent
// otherwise, as libFuzzer wants.
void note_outcome(const char* loader, const std::string* error);

// What the scene_json and command targets share: the input's scene text (its first part) loaded
// from scratch_dir() with the later parts written there as mesh.obj and mesh.mtl, the outcome
// noted, and an accepted scene checked. nullopt when the loader refused it (a normal outcome).
std::optional<Scene> load_native_input(const uint8_t* data, size_t size);

}  // namespace phongref::fuzz
