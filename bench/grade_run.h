// One whole `phongref grade` run of a benchmark's class folder, timed in wall and CPU seconds:
// shared by the image and shader class benchmarks (grade_bench.cpp, shader_grade_bench.cpp).
// Not for: building a class (each benchmark builds its own).
#pragma once
#include <sys/resource.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <string>

namespace bench {

struct GradeRun {
    bool ok = false;
    double seconds = 0;      // wall clock
    double cpu_seconds = 0;  // user + system of the grader and every child it waited for
};

// User + system CPU time of the waited-for child processes so far.
inline double children_cpu_seconds() {
    rusage u{};
    getrusage(RUSAGE_CHILDREN, &u);
    return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

// Grades dir/class against dir/assignment.toml into a fresh dir/out, the log (with
// PHONGREF_GRADE_TIMES's phase lines) in dir/grade.log.
inline GradeRun run_grade(const std::string& cli, const std::string& dir) {
    const std::string command = std::string("PHONGREF_GRADE_TIMES=1 '") + cli + "' grade " + dir + "/assignment.toml " + dir +
                                "/class --out " + dir + "/out --quiet > " + dir + "/grade.log 2>&1";
    std::filesystem::remove_all(dir + "/out");
    GradeRun r;
    const auto t0 = std::chrono::steady_clock::now();
    const double cpu0 = children_cpu_seconds();
    r.ok = std::system(command.c_str()) == 0;
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    r.cpu_seconds = children_cpu_seconds() - cpu0;
    return r;
}

}  // namespace bench
