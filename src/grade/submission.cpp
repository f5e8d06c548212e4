#include "grade/submission.h"

#include <cmath>
#include <filesystem>

namespace phongref {

namespace fs = std::filesystem;

int64_t submission_pixel_limit(const Assignment& a) { return 4 * int64_t(a.width) * a.height; }

namespace {

bool inside(const fs::path& folder, const fs::path& p) {
    auto f = folder.begin(), q = p.begin();
    for (; f != folder.end(); ++f, ++q)
        if (q == p.end() || *f != *q) return false;
    return true;
}

}  // namespace

Submission read_submission(const std::string& root, const std::string& student_dir, const AssignmentScene& scene,
                           const Assignment& a) {
    Submission s;
    const fs::path path = fs::path(student_dir) / scene.image;
    s.path = path.string();
    auto problem = [&](ImageProblem p, const std::string& m) { s.problems.push_back({p, m}); };
    std::error_code ec;
    const fs::file_status link = fs::symlink_status(path, ec);
    if (ec || !fs::exists(link)) {
        problem(ImageProblem::missing, scene.image + " is missing");
        return s;
    }
    // A symlink (or a student folder that is one) may lead anywhere: only what resolves inside
    // the submissions folder is read.
    const fs::path real = fs::weakly_canonical(path, ec);
    const fs::path real_root = fs::weakly_canonical(root, ec);
    if (ec || !inside(real_root, real)) {
        problem(ImageProblem::outside, scene.image + " leads outside the submissions folder and was not read");
        return s;
    }
    if (!fs::is_regular_file(real, ec)) {
        problem(ImageProblem::unreadable, scene.image + " is not a regular file");
        return s;
    }
    ImageFileInfo info;
    auto image = read_image(real.string(), false, &info, submission_pixel_limit(a));
    if (!image) {
        if (info.too_large) {
            problem(ImageProblem::too_large, scene.image + " claims " + std::to_string(info.width) + "x" + std::to_string(info.height) +
                                                 " pixels, more than this assignment reads; it was not decoded");
        } else {
            std::string m = image.error().message;
            const std::string prefix = real.string() + ": ";
            if (m.rfind(prefix, 0) == 0) m = m.substr(prefix.size());
            problem(ImageProblem::unreadable, scene.image + " cannot be read (corrupt or truncated?): " + m);
        }
        return s;
    }
    s.linear_file = info.format != "png" && info.format != "jpeg";
    if (info.width != a.width || info.height != a.height) {
        problem(ImageProblem::wrong_size, scene.image + " is " + std::to_string(info.width) + "x" + std::to_string(info.height) +
                                              ", the assignment asks for " + std::to_string(a.width) + "x" + std::to_string(a.height));
        return s;
    }
    const bool png = info.format == "png";
    if (a.encoding == Encoding::srgb_png && !(png && info.bits == 8))
        problem(ImageProblem::depth, scene.image + " is " + (png ? std::to_string(info.bits) + "-bit PNG" : info.format) +
                                         ", the assignment asks for 8-bit sRGB PNG (graded as " + (s.linear_file ? "linear" : "sRGB") + ")");
    if (a.encoding == Encoding::linear_exr && png)
        problem(ImageProblem::depth, scene.image + " is a PNG, the assignment asks for linear EXR (graded as sRGB-encoded)");
    const int ch = info.channels;
    if (ch == 2 || ch == 4) problem(ImageProblem::alpha, scene.image + " has an alpha channel, which is ignored");
    if (ch < 3) problem(ImageProblem::channels, scene.image + " is grey; graded with R = G = B");
    if (ch > 4) problem(ImageProblem::channels, scene.image + " has " + std::to_string(ch) + " channels; the first three are graded");
    Image rgb(a.width, a.height, 3);
    int64_t nonfinite = 0;
    for (int y = 0; y < a.height; ++y)
        for (int x = 0; x < a.width; ++x)
            for (int c = 0; c < 3; ++c) {
                float v = image->at(x, y, ch < 3 ? 0 : c);
                if (!std::isfinite(v)) {
                    ++nonfinite;
                    s.infinite += std::isinf(v);
                    v = 0;
                }
                rgb.at(x, y, c) = v;
            }
    if (nonfinite > 0)
        problem(ImageProblem::nonfinite, scene.image + " holds " + std::to_string(nonfinite) + " NaN or infinite values (graded as 0)");
    if (s.infinite > 0) {
        Image kept = rgb;
        for (int y = 0; y < a.height; ++y)
            for (int x = 0; x < a.width; ++x)
                for (int c = 0; c < 3; ++c)
                    if (const float v = image->at(x, y, ch < 3 ? 0 : c); std::isinf(v)) kept.at(x, y, c) = v;
        s.with_infinities = std::move(kept);
    }
    s.image = std::move(rgb);
    return s;
}

bool gradable(const Submission& s, const Assignment& a) {
    if (!s.image) return false;
    for (const SubmissionProblem& p : s.problems)
        if (a.rule(p.problem) == ProblemRule::zero) return false;
    return true;
}

}  // namespace phongref
