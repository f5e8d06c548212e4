// The phongref adapter (phongref_adapter.h).
#include "crossval/phongref_adapter.h"

#include <chrono>
#include <cmath>

#include "masks/masks.h"
#include "raster/render.h"

namespace phongref {

namespace {

BatchResult phongref_render(const std::vector<RenderRequest>& requests, const RunSettings& settings,
                            const std::function<Precision(const Scene&, const TermPass&)>& precision,
                            const std::vector<ExternalImages>* visibility) {
    BatchResult out;
    const auto start = std::chrono::steady_clock::now();
    RenderContext context;  // the batch's frames reuse one set of buffers
    for (const RenderRequest& q : requests) {
        RenderOptions o;
        o.threads = settings.threads;
        o.passes = true;
        o.per_light = true;
        const RenderResult r = render(*q.scene, o, context);
        ExternalImages ext;
        ext.seconds = ext.process_seconds = r.stats.seconds;
        const int w = r.color.width(), h = r.color.height();
        const ExternalImages* seen = visibility && q.case_index >= 0 && size_t(q.case_index) < visibility->size() &&
                                             (*visibility)[size_t(q.case_index)].coverage.size() > 0
                                         ? &(*visibility)[size_t(q.case_index)]
                                         : nullptr;
        if (seen) {
            ext.coverage = seen->coverage;
            ext.object_id = seen->object_id;
            ext.depth = seen->depth;
            ext.extras = seen->extras;
        } else {
            ext.coverage = Image(w, h, 1);
            for (int y = 0; y < h; ++y)
                for (int x = 0; x < w; ++x)
                    ext.coverage.at(x, y) =
                        r.passes.coverage.at(x, y) >= kFullCoverage && std::isfinite(r.passes.depth.at(x, y)) ? 1.0f : 0.0f;
            ext.object_id = object_id_image(*q.scene, settings.threads);
        }
        for (const TermPass& t : q.passes) {
            ext.passes.push_back(term_image(r, t.term, t.light));
            // The policy's renderer's precision where it states one (a 16-bit PNG), else the
            // float kernels' (core.cpp's kPhongrefPrecision).
            ext.precision.push_back(precision ? precision(*q.scene, t) : Precision{0, 1e-6});
        }
        out.scenes.push_back(std::move(ext));
    }
    out.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return out;
}

}  // namespace

Adapter phongref_adapter(const Adapter& policy, std::shared_ptr<const std::vector<ExternalImages>> visibility) {
    Adapter a;
    a.name = policy.name;
    a.display_name = "phongref (" + policy.display_name + "'s checks)";
    a.thresholds = policy.thresholds;
    a.surplus_highlight_share = policy.surplus_highlight_share;
    // The policy's sampling offset too: the masks, and so what a mutation can be seen in, must
    // be the ones the renderer's own run uses.
    a.sample_offset_px = policy.sample_offset_px;
    a.checks = policy.checks;
    a.precision = policy.precision;
    if (visibility) a.shading_exclusions = policy.shading_exclusions;
    a.render = [precision = policy.precision, visibility](const std::vector<RenderRequest>& r, const RunSettings& s) {
        return phongref_render(r, s, precision, visibility.get());
    };
    return a;
}

}  // namespace phongref
