// The scene generator's stages over one plain struct, GenScene: scale and image, objects, ground,
// camera, lights, materials, each drawn from one Rng in a fixed order, then the writer. Not for:
// callers who want a scene (random_scene.h) or a check of one (the loader, src/masks/checkable.h).
//
// The stages are the generator's own: each must draw the same numbers in the same order as it
// always has, or every seed's scenes change (tests/gen_scene_test.cpp, random_scene_test.cpp).
// No function here is inline, not even the small members: an inline copy compiled in another
// file (with FMA contraction) could be the one the linker keeps, and the drawn text would then
// depend on which file called it first (random_scene.cpp's top comment says why that matters).
#pragma once
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "math/vec.h"
#include "scenegen/random_scene.h"

namespace phongref::scenegen {

// xoshiro256** (Blackman and Vigna), its state filled by splitmix64 from (seed, index, draw), so
// that scene i of a stream is drawn without drawing scenes 0..i-1. Draw 0 is the stream of
// (seed, index) alone, as before draws existed; a redraw k >= 1 mixes k in.
class Rng {
public:
    Rng(uint64_t seed, uint64_t index, uint64_t draw);
    uint64_t next();
    double u01();  // [0, 1), 53 bits
    double uniform(double lo, double hi);
    double log_uniform(double lo, double hi);
    int integer(int lo, int hi);  // inclusive; the modulo bias (< 2^-50) does not matter here
    bool chance(double p);
    Vec3d unit_vector();  // uniform on the unit sphere: rejection from the cube, then normalised
    Vec3d in_ball();      // uniform in the unit ball

private:
    uint64_t s_[4];
};

struct Aabb {
    Vec3d lo{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
             std::numeric_limits<double>::infinity()};  // empty until a point is added
    Vec3d hi{-lo.x, -lo.y, -lo.z};
    void add(Vec3d p);
    void add(const Aabb& b);
    Vec3d centre() const;
    Vec3d size() const;
    double radius() const;  // of the bounding sphere about centre()
    Aabb shifted(Vec3d t) const;
    std::vector<Vec3d> corners() const;
};

enum class Kind { sphere, card, box, obj, ground };

struct GenObject {
    Kind kind = Kind::sphere;
    std::string name, label;
    int material = 0;
    int triangles = 0;
    double drawn_size = 0;  // the size drawn for it (diameter, edge): a lift off the ground is a share of it
    // shape parameters in object space
    double radius = 1;
    int segments = 32, rings = 16;
    Vec3d normal{0, 1, 0}, u{1, 0, 0};
    bool write_u = false;
    double size[2] = {1, 1};
    Vec3d half{0.5, 0.5, 0.5};
    int mesh = 0;
    std::string file;                              // obj: the mesh file as written into the scene
    const std::vector<Vec3d>* vertices = nullptr;  // obj: the file's vertex positions
    // transform: steps as JSON and their composite; the placement offset comes last, written
    // into center / min / max when there are no steps (bake), else as a final translate
    std::vector<std::string> steps;
    Mat4 local;
    bool as_matrix = false;  // write the whole transform as one "matrix" step
    Vec3d offset{0, 0, 0};
    Aabb local_box;  // of the shape under `local`
    // Framing: points (under `local`) the camera must see, each grown by fit_radius (a sphere's
    // centre and radius, else box or plane corners or mesh vertices with radius 0).
    std::vector<Vec3d> fit_points;
    double fit_radius = 0;
    Aabb world_box() const;
    Mat4 full() const;
};

struct GenLight {
    std::string type, name, label;
    Vec3d position, direction;
    double cutoff = 90, exponent = 0;
    bool write_exponent = true;
    double att[3] = {1, 0, 0};
    bool exact_att = false, write_att = true;
    std::string att_case;
    Rgbd La{0, 0, 0}, Ld{1, 1, 1}, Ls{1, 1, 1};
};

struct GenMaterial {
    std::string name;
    Rgbd ka{0, 0, 0}, kd{0, 0, 0}, ks{0, 0, 0}, ke{0, 0, 0};
    double shininess = 1;
    bool phong = false, write_model = true;
    bool ks_grey_number = false;
};

struct GenCamera {
    bool ortho = false;
    bool below = false;  // looking up at the ground from below
    Vec3d w{0, 0, 1};    // unit, from the target towards the eye, as drawn
    double d = 0;        // distance from the target to the eye, before rounding
    Vec3d eye, target, up;  // as written
    double fov_y = 0, view_height = 0, near = 0, far = 0;
};

// One drawn scene in world units, before it is written.
struct GenScene {
    uint64_t seed = 0, index = 0, draw = 0;
    double S = 1;  // the global scale every world size is drawn relative to
    std::string scale_label;
    int width = 0, height = 0;
    bool ground = false;         // a ground plane at y = 0, which the objects rest on or float over
    bool allow_overlap = false;  // objects may intersect
    std::vector<GenObject> objects;  // the ground among them once draw_ground ran
    int triangles = 0;               // of the objects, not the ground
    std::string ground_label;
    Vec3d C{0, 0, 0};  // centre of the objects' bounding box
    double R = 1;      // its bounding radius (at least 1e-3 S)
    GenCamera camera;
    std::string shading = "phong";
    std::vector<GenLight> lights;
    Rgbd ambient{0, 0, 0};
    std::vector<GenMaterial> materials;
    bool omit_material = false;  // one material, written as the default (no "material" fields)
    bool one_sided = false;
};

// The stages, in the order draw_gen_scene runs them; each reads what the earlier ones drew.
void draw_scale_and_image(Rng& rng, const RandomSceneOptions& options, GenScene& scene);
void draw_objects(Rng& rng, const RandomSceneOptions& options, GenScene& scene);  // not the ground
void draw_ground(Rng& rng, GenScene& scene);  // also sets C and R
void draw_camera(Rng& rng, GenScene& scene);
void draw_lights(Rng& rng, GenScene& scene);
void draw_materials(Rng& rng, GenScene& scene);  // also the sides, and cards turned to the eye

// Every stage on Rng(seed, index, draw).
GenScene draw_gen_scene(uint64_t seed, uint64_t index, uint64_t draw, const RandomSceneOptions& options);
// The scene file text of docs/scene-format.md, numbers as short_number writes them.
std::string write_gen_scene(const GenScene& scene);

}  // namespace phongref::scenegen
