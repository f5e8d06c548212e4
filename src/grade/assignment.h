// A coursework assignment as the grader reads it (docs/grading.md): the scenes students render,
// the image each is handed in as, the colour encoding and size asked for, the rubric of criteria
// with points and tolerances, and the rules for what students hand in that cannot be graded as
// asked. Read from TOML or JSON; one schema for both. Not for: grading (grade.h).
#pragma once
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "base/error.h"
#include "scene/import_scene.h"
#include "scene/scene.h"

namespace phongref {

// What students are told to hand in: sRGB-encoded 8-bit PNG, or linear float EXR.
enum class Encoding { srgb_png, linear_exr };

// The rubric's criteria, each a measurement of the student's image against phongref's render.
enum class CriterionKind {
    overall,             // share of pixels outside the tolerance band
    falloff,             // the cosine law: exponent of the diffuse term's dependence on n.l
    highlight_position,  // distance of each highlight's centre from phongref's
    highlight_size,      // FWHM of each highlight against phongref's (the shininess)
    ambient,             // the level where no light reaches
    attenuation,         // how the diffuse term falls with the distance to an attenuated light
    specular_model,      // Phong's r.v against Blinn-Phong's n.h
    term_colours,        // Ld on the diffuse term and Ls on the specular, channel by channel
    outliers,            // compared pixels far outside the tolerance band (in band widths), however few
};
inline constexpr std::array<CriterionKind, 9> kAllCriteria = {
    CriterionKind::overall, CriterionKind::falloff, CriterionKind::highlight_position,
    CriterionKind::highlight_size, CriterionKind::ambient, CriterionKind::attenuation,
    CriterionKind::specular_model, CriterionKind::term_colours, CriterionKind::outliers};
const char* criterion_name(CriterionKind kind);  // "overall", "highlight-position", ...
std::optional<CriterionKind> parse_criterion(const std::string& name);
// The default tolerance of each criterion; docs/grading.md gives the reason for each value.
double default_tolerance(CriterionKind kind);

struct Criterion {
    CriterionKind kind = CriterionKind::overall;
    double points = 0;
    double tolerance = 0;
};

// Problems with a handed-in image, and how the rubric scores them: `zero` gives the scene's
// criteria no points, `grade` grades what can be read (alpha dropped, grey taken as R = G = B,
// 16-bit and float values used as they are; a wrong size is never gradable).
enum class ImageProblem { missing, unreadable, too_large, wrong_size, channels, alpha, depth, nonfinite, outside };
inline constexpr std::array<ImageProblem, 9> kAllImageProblems = {
    ImageProblem::missing, ImageProblem::unreadable, ImageProblem::too_large, ImageProblem::wrong_size,
    ImageProblem::channels, ImageProblem::alpha, ImageProblem::depth, ImageProblem::nonfinite,
    ImageProblem::outside};
const char* problem_name(ImageProblem problem);  // "missing", "wrong-size", ...
enum class ProblemRule { zero, grade };

struct AssignmentScene {
    std::string name;    // the key of the scene in reports and the gradebook
    std::string file;    // the scene file, resolved against the assignment's folder
    std::string image;   // the file name each student's folder holds for it
    Scene scene;         // loaded, with the assignment's image size
    // The same scene as other correct submissions may draw it (spheres as icospheres, where the
    // assignment's sphere-meshes allows them): the tolerance band takes in their renders too.
    std::vector<Scene> alternatives;
};

// What students hand in: images of the scenes, or a shader pair that phongref-gl draws them with
// (docs/shader-assignments.md), graded by grade_shader_class (src/shader_grade).
enum class Submit { images, shaders };
struct ShaderFiles {
    std::string vertex, fragment;  // plain file names in each student's folder
};

// hidden-lights: "point", "directional", "spot"; hidden-objects: "sphere", "box", "plane" (the
// ground counts as a plane); hidden-models: "phong", "blinn-phong" (docs/shader-assignments.md).
struct HiddenKinds {
    std::vector<std::string> lights, objects, models;
    // hidden-shading, hidden-sides: the one shading mode and facing rule the hand-out's pair
    // computes (the pair is told neither, so one value each, not a list); empty: "phong" and
    // "two", every generated scene drawn so (docs/shader-assignments.md).
    std::string shading, sides;
};
inline constexpr const char* kHiddenLightKinds[] = {"point", "directional", "spot"};
inline constexpr const char* kHiddenObjectKinds[] = {"sphere", "box", "plane"};
inline constexpr const char* kHiddenModelKinds[] = {"phong", "blinn-phong"};
inline constexpr const char* kHiddenShadingModes[] = {"phong", "gouraud", "flat"};
inline constexpr const char* kHiddenSides[] = {"two", "one"};

struct Assignment {
    std::string title;
    Submit submit = Submit::images;
    ShaderFiles shaders;  // submit == shaders only
    // submit == shaders only: scenes drawn by the generator from the staff's seed, graded as the
    // listed ones and reported apart (shader_grade.h); not in `scenes`.
    int hidden_scenes = 0;
    uint64_t hidden_seed = 0;
    // The kinds the hidden scenes may hold (hidden-lights, hidden-objects, hidden-models), as the
    // scene format names them; an empty list (the key absent) allows every kind.
    HiddenKinds hidden_kinds;
    std::string path;    // the assignment file
    Encoding encoding = Encoding::srgb_png;
    int width = 512, height = 512;
    std::vector<AssignmentScene> scenes;
    std::vector<Criterion> rubric;
    std::array<ProblemRule, kAllImageProblems.size()> rules{};  // indexed by ImageProblem
    // The shininess factors tried by the diagnosis ("shininess off by a factor").
    std::vector<double> shininess_factors = {0.25, 0.5, 2, 4};
    ProblemRule rule(ImageProblem p) const { return rules[size_t(p)]; }
    double total_points() const;
};

// Limits of an assignment (docs/grading.md, "Limits"), checked before any scene is loaded. A
// course sets a handful of scenes; 100 is far above that and keeps a class's run (students x
// scenes images, each up to 4x the assignment's pixels read and two PNGs written) bounded.
inline constexpr size_t kMaxAssignmentScenes = 100;
// The assignment file itself: 100 scenes with a rubric are a few kilobytes.
inline constexpr int64_t kMaxAssignmentBytes = int64_t(1) << 20;

// Loads a .toml or .json assignment and every scene it names. Errors: one line
// "<file>: <key>: <cause>".
// An assignment of no scenes yet at this size: every criterion at its default tolerance for one
// point, every file problem scoring zero (for tests and tools that add their own scenes).
Assignment every_criterion_assignment(const std::string& path, int width, int height);

// Scenes load with `options` (--allow-outside and --strict of the command line).
Expected<Assignment> load_assignment(const std::string& path, const ImportOptions& options = {});

}  // namespace phongref
