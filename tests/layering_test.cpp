// The layer order of docs/architecture.md ("Layers") held over the source tree: a file of
// src/<layer>/ or exporters/<layer>/ may `#include "..."` only its own layer and the layers of
// lower rows of that table, never a layer of its own row or a higher one. The order is read
// from the document, so the document and the check cannot drift apart.
// Not for: system headers (<...>), the tests' and benchmarks' own includes, or the link graph
// (CMakeLists.txt links each layer's library to the layers below it).
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "support.h"

namespace fs = std::filesystem;

namespace {

// Layer name -> its row in the table (0: the bottom, base).
using LayerRows = std::map<std::string, int>;

// The rows "| 3 | `shading`, `render_api` | ..." after the heading "## Layers", up to the next
// heading: each backquoted name of the second column is a layer of that row.
LayerRows read_layer_table(const std::string& markdown) {
    LayerRows rows;
    std::istringstream in(markdown);
    std::string line;
    bool inside = false;
    const std::regex row(R"(^\|\s*(\d+)\s*\|([^|]*)\|)"), name("`([a-z_]+)`");
    while (std::getline(in, line)) {
        if (line.rfind("#", 0) == 0) {
            inside = line == "## Layers";
            continue;
        }
        std::smatch m;
        if (!inside || !std::regex_search(line, m, row)) continue;
        const int level = std::stoi(m[1]);
        const std::string names = m[2];
        for (auto it = std::sregex_iterator(names.begin(), names.end(), name); it != std::sregex_iterator(); ++it)
            rows[(*it)[1]] = level;
    }
    return rows;
}

// The layer of a file below `root`: src/<layer>/... or exporters/<layer>/...
std::string layer_of_file(const fs::path& relative) {
    auto it = relative.begin();
    if (it == relative.end() || ++it == relative.end()) return "";
    return it->string();
}

// Every breach of the order in the sources under root/src and root/exporters, one line each:
// "src/scene/scene.h:12: scene (row 2) includes raster/render.h (raster, row 4)".
std::vector<std::string> include_violations(const fs::path& root, const LayerRows& rows) {
    std::vector<std::string> out;
    const std::regex include(R"(^\s*#\s*include\s*"([^"]+)\")");
    for (const char* top : {"src", "exporters"}) {
        if (!fs::exists(root / top)) continue;
        for (const auto& entry : fs::recursive_directory_iterator(root / top)) {
            if (!entry.is_regular_file()) continue;
            const std::string ext = entry.path().extension().string();
            if (ext != ".h" && ext != ".cpp" && ext != ".inc") continue;
            const fs::path relative = fs::relative(entry.path(), root);
            const std::string layer = layer_of_file(relative);
            auto own = rows.find(layer);
            std::ifstream in(entry.path());
            std::string line;
            for (int n = 1; std::getline(in, line); ++n) {
                std::smatch m;
                if (!std::regex_search(line, m, include)) continue;
                const std::string target = m[1];
                const std::string target_layer = target.substr(0, target.find('/'));
                const std::string place = relative.generic_string() + ":" + std::to_string(n) + ": ";
                if (own == rows.end()) {
                    out.push_back(place + "the folder " + layer + " is not in the table");
                    break;
                }
                if (target_layer == layer) continue;
                auto other = rows.find(target_layer);
                if (target.find('/') == std::string::npos || other == rows.end())
                    out.push_back(place + "\"" + target + "\" is not in a layer of the table");
                else if (other->second >= own->second)
                    out.push_back(place + layer + " (row " + std::to_string(own->second) + ") includes " + target +
                                  " (" + target_layer + ", row " + std::to_string(other->second) + ")");
            }
        }
    }
    std::sort(out.begin(), out.end());
    return out;
}

LayerRows documented_rows() {
    return read_layer_table(phongref::test::read_text(phongref::test::source_dir() + "/docs/architecture.md"));
}

std::string joined(const std::vector<std::string>& lines) {
    std::string s;
    for (const std::string& l : lines) s += l + "\n";
    return s;
}

}  // namespace

TEST(Layering, TableNamesEveryFolderOnce) {
    const LayerRows rows = documented_rows();
    ASSERT_FALSE(rows.empty()) << "no \"## Layers\" table in docs/architecture.md";
    EXPECT_EQ(rows.at("base"), 0);  // the bottom row: it includes nothing of phongref's
    std::set<std::string> folders;
    for (const char* top : {"src", "exporters"})
        for (const auto& entry : fs::directory_iterator(fs::path(phongref::test::source_dir()) / top))
            if (entry.is_directory()) folders.insert(entry.path().filename().string());
    for (const std::string& f : folders) EXPECT_TRUE(rows.count(f)) << f << " has no row in docs/architecture.md's table";
    for (const auto& [layer, row] : rows) EXPECT_TRUE(folders.count(layer)) << layer << " is in the table but is no folder";
}

TEST(Layering, EveryIncludeFollowsTheDocumentedOrder) {
    const LayerRows rows = documented_rows();
    ASSERT_FALSE(rows.empty());
    const std::vector<std::string> bad = include_violations(phongref::test::source_dir(), rows);
    EXPECT_TRUE(bad.empty()) << joined(bad);
}

// The check itself on a small tree written here, with an expected answer worked out by hand:
// an include of a higher row, one of a sibling on the same row, and one of a folder the table
// does not know are each reported; includes of the own layer and of lower rows are not.
TEST(Layering, ReportsIncludesAgainstTheOrder) {
    const LayerRows rows = read_layer_table(
        "# x\n## Layers\n| row | layers |\n|---|---|\n| 0 | `base` |\n| 1 | `scene`, `image` |\n| 2 | `raster` |\n## Next\n| 3 | `cli` |\n");
    ASSERT_EQ(rows, (LayerRows{{"base", 0}, {"scene", 1}, {"image", 1}, {"raster", 2}}));  // cli: after the next heading
    const std::string root = phongref::test::make_temp_dir("layering");
    fs::create_directories(root + "/src/scene");
    fs::create_directories(root + "/src/raster");
    phongref::test::write_text(root + "/src/scene/scene.h",
                               "#include <vector>\n#include \"scene/camera.h\"\n#include \"base/error.h\"\n"
                               "#include \"raster/render.h\"\n  #  include \"image/image.h\"\n#include \"tools/x.h\"\n");
    phongref::test::write_text(root + "/src/raster/render.cpp", "#include \"scene/scene.h\"\n#include \"image/image.h\"\n");
    const std::vector<std::string> expected = {
        "src/scene/scene.h:4: scene (row 1) includes raster/render.h (raster, row 2)",
        "src/scene/scene.h:5: scene (row 1) includes image/image.h (image, row 1)",
        "src/scene/scene.h:6: \"tools/x.h\" is not in a layer of the table",
    };
    EXPECT_EQ(include_violations(root, rows), expected);
    fs::remove_all(root);
}
