// docs/batch.md's Slurm recipes run for real (ctest -L slurm): a one-node cluster (munged,
// slurmctld, slurmd) started on localhost inside a temporary folder, the page's shard and merge
// scripts submitted as the page writes them, the merges compared with one-process runs.
// Not for: the merges' refusals (batch_run_test.cpp, grade_cli_test.cpp) or Slurm itself.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include "crossval/subprocess.h"
#include "image/image.h"
#include "raster/render.h"
#include "scene/import_scene.h"
#include "support.h"

extern char** environ;

namespace phongref {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

// A path as one shell word (the paths here hold no quote).
std::string sh_quoted(const std::string& s) { return "'" + s + "'"; }

// ---- The recipes, read out of docs/batch.md -------------------------------------------------

// The page's indented code, cut at blank lines: each script and each submission is one piece.
std::vector<std::string> code_pieces(const std::string& markdown) {
    std::vector<std::string> pieces;
    std::string piece, line;
    std::istringstream in(markdown);
    auto flush = [&] {
        if (!piece.empty()) pieces.push_back(piece);
        piece.clear();
    };
    while (std::getline(in, line)) {
        if (line.rfind("    ", 0) == 0) piece += line.substr(4) + "\n";
        else flush();
    }
    flush();
    return pieces;
}

// The script whose header comment names it ("#!/bin/sh\n# NAME: ..."), or "".
std::string doc_script(const std::vector<std::string>& pieces, const std::string& name) {
    for (const std::string& p : pieces)
        if (p.rfind("#!/bin/sh\n# " + name + ":", 0) == 0) return p;
    return "";
}

// The submission of `shard_script` with this test's own arguments after the script's name and
// `array_option` after `sbatch --parsable` (docs/batch.md names both changes), then a line
// printing the array's job id. "" when the page's submission does not have that shape.
std::string test_submission(const std::vector<std::string>& pieces, const std::string& shard_script,
                            const std::string& arguments, const std::string& array_option) {
    const std::string head = "sbatch --parsable " + shard_script + " ";
    for (const std::string& p : pieces) {
        const size_t at = p.find(head);
        if (at == std::string::npos) continue;
        const size_t close = p.find(")\n", at);
        if (close == std::string::npos) return "";
        return p.substr(0, at) + "sbatch --parsable " + array_option + " " + shard_script + " " + arguments + p.substr(close) +
               "echo \"array $array\"\n";
    }
    return "";
}

// ---- A one-node cluster in a temporary folder -----------------------------------------------

// A free TCP port on the loopback, chosen by the kernel: the cluster's ports can clash neither
// with Slurm's defaults (6817, 6818) nor with another run of this test.
int free_port(int& fd) {
    fd = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t n = sizeof a;
    if (fd < 0 || bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 || getsockname(fd, reinterpret_cast<sockaddr*>(&a), &n) != 0)
        return 0;
    return ntohs(a.sin_port);
}

// A Slurm or munge program: the daemons live in /usr/sbin, which a user's PATH may not hold.
std::string tool(const std::string& name) {
    const std::string on_path = find_on_path(name);
    return !on_path.empty() ? on_path : fs::exists("/usr/sbin/" + name) ? "/usr/sbin/" + name : "";
}

// Every process that carries the cluster's SLURM_CONF but this one: the daemons, slurmscriptd,
// slurmstepd and the jobs' scripts (sbatch hands the jobs the submitting shell's environment).
std::vector<pid_t> processes_with_conf(const std::string& conf) {
    std::vector<pid_t> found;
    const std::string mark = "SLURM_CONF=" + conf + std::string(1, '\0');
    std::error_code ec;
    for (const auto& p : fs::directory_iterator("/proc", ec)) {
        const std::string name = p.path().filename().string();
        if (name.empty() || name.find_first_not_of("0123456789") != std::string::npos || std::stoi(name) == getpid()) continue;
        const std::string environ_text = test::read_text(p.path().string() + "/environ");
        if (environ_text.rfind(mark, 0) == 0 || environ_text.find(std::string(1, '\0') + mark) != std::string::npos)
            found.push_back(std::stoi(name));
    }
    return found;
}

pid_t parent_of(pid_t pid) {
    const std::string stat = test::read_text("/proc/" + std::to_string(pid) + "/stat");
    const size_t after_name = stat.rfind(')');  // the name in parentheses may hold spaces
    int ppid = 0;
    if (after_name != std::string::npos) std::sscanf(stat.c_str() + after_name + 1, " %*c %d", &ppid);
    return ppid;
}

// SIGKILL to every process of the cluster until none is left (10 s at most: the kernel takes
// milliseconds); what is still there then.
std::vector<pid_t> kill_processes_with_conf(const std::string& conf) {
    const auto end = Clock::now() + std::chrono::seconds(10);
    std::vector<pid_t> left;
    while (!(left = processes_with_conf(conf)).empty() && Clock::now() < end) {
        for (pid_t pid : left) kill(pid, SIGKILL);
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return left;
}

struct Cluster {
    std::string dir, conf;
    std::string env;  // a shell prefix: this cluster's SLURM_CONF, and the built phongref first on PATH
    std::vector<std::pair<std::string, pid_t>> daemons;  // in start order
    std::vector<std::string> jobs;                       // cancelled on stop, finished or not
    pid_t guard = -1;      // cleans up after a test killed before stop() (start_guard)
    int guard_pipe = -1;   // its write end: closed by stop(), or by the kernel when this test dies

    Cluster() = default;
    Cluster(const Cluster&) = delete;
    Cluster& operator=(const Cluster&) = delete;
    ~Cluster() { stop(); }

    std::string start();
    void stop();
    std::string logs() const;
    test::CommandResult run(const std::string& command) const { return test::run("cd " + sh_quoted(dir + "/work") + " && " + env + command); }

  private:
    std::string spawn(const std::string& name, const std::vector<std::string>& argv);
    std::string wait_until(const std::string& what, double seconds, const std::function<bool()>& ready);
    std::string start_guard();
    bool only_daemons_left() const;
};

// fork + execve with the cluster's SLURM_CONF. The daemon runs in the foreground in a process
// group of its own and is killed with this test (PR_SET_PDEATHSIG) should the test itself be
// killed before it stops them; its output goes to log/NAME.out.
std::string Cluster::spawn(const std::string& name, const std::vector<std::string>& argv) {
    std::vector<std::string> env_strings;
    for (char** e = environ; *e; ++e)
        if (std::string(*e).rfind("SLURM_CONF=", 0) != 0) env_strings.push_back(*e);
    env_strings.push_back("SLURM_CONF=" + conf);
    std::vector<char*> envp, args;
    for (std::string& s : env_strings) envp.push_back(s.data());
    envp.push_back(nullptr);
    std::vector<std::string> argv_copy = argv;
    for (std::string& s : argv_copy) args.push_back(s.data());
    args.push_back(nullptr);
    const std::string log = dir + "/log/" + name + ".out";
    const pid_t parent = getpid();
    const pid_t pid = fork();
    if (pid < 0) return name + ": fork failed";
    if (pid == 0) {  // only async-signal-safe calls until execve
        setpgid(0, 0);
        prctl(PR_SET_PDEATHSIG, SIGKILL);
        if (getppid() != parent) _exit(126);
        const int out = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644), in = open("/dev/null", O_RDONLY);
        if (out < 0 || in < 0) _exit(126);
        dup2(in, 0), dup2(out, 1), dup2(out, 2);
        execve(args[0], args.data(), envp.data());
        _exit(127);
    }
    daemons.emplace_back(name, pid);
    return "";
}

// Polls `ready` until it holds; "" or what did not happen, also when a daemon exited meanwhile.
std::string Cluster::wait_until(const std::string& what, double seconds, const std::function<bool()>& ready) {
    const auto end = Clock::now() + std::chrono::duration<double>(seconds);
    while (!ready()) {
        for (auto& [name, pid] : daemons) {
            int status = 0;
            if (pid > 0 && waitpid(pid, &status, WNOHANG) == pid) {
                pid = -1;
                return name + " exited (status " + std::to_string(status) + ") before " + what;
            }
        }
        if (Clock::now() > end) return what + ": not within " + std::to_string(int(seconds)) + " s";
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return "";
}

std::string Cluster::start() {
    dir = test::make_temp_dir("slurm");
    conf = dir + "/slurm.conf";
    env = "SLURM_CONF=" + sh_quoted(conf) + " PATH=" + sh_quoted(fs::path(test::cli_path()).parent_path().string()) + ":\"$PATH\" ";
    for (const char* sub : {"munge", "key", "state", "spool", "log", "work"}) fs::create_directories(dir + "/" + sub);
    if (std::string e = start_guard(); !e.empty()) return e;
    // munged wants its socket's folder and every parent searchable by all, its key's folder private.
    chmod(dir.c_str(), 0755), chmod((dir + "/munge").c_str(), 0755), chmod((dir + "/key").c_str(), 0700);
    for (const char* name : {"mungekey", "munged", "slurmctld", "slurmd", "sbatch", "scontrol", "sinfo", "scancel"})
        if (tool(name).empty()) return std::string(name) + " not found: `bash scripts/bootstrap.sh test` installs slurm-wlm and munge";
    const std::string key = dir + "/key/munge.key", socket_path = dir + "/munge/munge.socket";
    if (auto k = test::run(tool("mungekey") + " --create --keyfile=" + sh_quoted(key)); k.exit_code != 0) return "mungekey: " + k.output;
    std::string e = spawn("munged", {tool("munged"), "--foreground", "--socket=" + socket_path, "--key-file=" + key,
                                     "--pid-file=" + dir + "/munge/munged.pid", "--log-file=" + dir + "/log/munged.log",
                                     "--seed-file=" + dir + "/munge/munged.seed"});
    // 20 s: munged makes its socket in well under a second; the rest is room for a loaded machine.
    if (e.empty()) e = wait_until("munged's socket", 20, [&] { return fs::exists(socket_path); });
    if (!e.empty()) return e;

    // The node's name as slurmd finds it for this machine (`slurmd -C`'s first word).
    const auto node = test::run(tool("slurmd") + " -C");
    if (node.exit_code != 0 || node.output.rfind("NodeName=", 0) != 0) return "slurmd -C: " + node.output;
    const std::string host = node.output.substr(9, node.output.find_first_of(" \n") - 9);
    int fd1 = -1, fd2 = -1;
    const int ctld_port = free_port(fd1), slurmd_port = free_port(fd2);
    close(fd1), close(fd2);
    if (!ctld_port || !slurmd_port) return "no free port on 127.0.0.1";
    std::ostringstream c;
    c << "ClusterName=phongreftest\nSlurmctldHost=" << host << "(127.0.0.1)\n"
      << "SlurmctldPort=" << ctld_port << "\nSlurmdPort=" << slurmd_port << "\n"
      << "SlurmUser=root\nSlurmdUser=root\nAuthType=auth/munge\nCredType=cred/munge\nAuthInfo=socket=" << socket_path << "\n"
      << "StateSaveLocation=" << dir << "/state\nSlurmdSpoolDir=" << dir << "/spool\n"
      << "SlurmctldPidFile=" << dir << "/slurmctld.pid\nSlurmdPidFile=" << dir << "/slurmd.pid\n"
      << "SlurmctldLogFile=" << dir << "/log/slurmctld.log\nSlurmdLogFile=" << dir << "/log/slurmd.log\n"
      // No cgroups: processes tracked by parentage, tasks not bound.
      << "ProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\nSwitchType=switch/none\nMpiDefault=none\n"
      << "SelectType=select/cons_tres\nSelectTypeParameters=CR_Core\nSchedulerType=sched/builtin\n"
      // Batch jobs scheduled at the next pass (every 2 s or so) rather than up to 3 s later.
      << "SchedulerParameters=batch_sched_delay=0\n"
      << "AccountingStorageType=accounting_storage/none\nJobAcctGatherType=jobacct_gather/none\nJobCompType=jobcomp/none\n"
      // Finished jobs stay visible to scontrol for 10 minutes, longer than this test runs.
      << "MinJobAge=600\nReturnToService=2\n"
      // 4 CPUs whatever the machine has (config_overrides): two shards (2 CPUs each) run side by
      // side, or a shard and a merge (1 CPU), so a merge without its dependency would start
      // before its shards are done, and fail.
      << "SlurmdParameters=config_overrides\nNodeName=" << host << " NodeAddr=127.0.0.1 CPUs=4 State=UNKNOWN\n"
      << "PartitionName=test Nodes=ALL Default=YES MaxTime=INFINITE State=UP\n";
    test::write_text(conf, c.str());
    e = spawn("slurmctld", {tool("slurmctld"), "-D", "-f", conf});
    if (e.empty()) e = spawn("slurmd", {tool("slurmd"), "-D", "-f", conf});
    // 60 s: the node registers and turns idle in 1-2 s here; the rest is room for a loaded machine.
    if (e.empty())
        e = wait_until("the node idle", 60, [&] { return run(tool("sinfo") + " -h -o %T").output.find("idle") != std::string::npos; });
    return e;
}

// A process forked before any thread exists (the first render comes later), in a process group
// of its own, deaf to Ctrl-C and SIGTERM: it waits for the end of the pipe that only this test
// holds (O_CLOEXEC: no daemon or command inherits it), which comes with stop() or with this
// test's death, however killed; it then kills what is left of the cluster (slurmstepd and jobs
// are not the test's children, so PR_SET_PDEATHSIG cannot reach them) and removes the folder.
std::string Cluster::start_guard() {
    int fds[2];
    if (pipe2(fds, O_CLOEXEC) != 0) return "pipe2 failed";
    guard = fork();
    if (guard < 0) return "fork failed";
    if (guard == 0) {
        close(fds[1]);
        setpgid(0, 0);
        for (int sig : {SIGINT, SIGTERM, SIGHUP, SIGPIPE}) signal(sig, SIG_IGN);
        char c;
        for (ssize_t n; (n = read(fds[0], &c, 1)) != 0;)
            if (n < 0 && errno != EINTR) break;
        kill_processes_with_conf(conf);
        std::error_code ec;
        fs::remove_all(dir, ec);
        _exit(0);
    }
    close(fds[0]);
    guard_pipe = fds[1];
    return "";
}

// Whether the jobs are gone: every process of the cluster is a daemon or a daemon's child
// (slurmscriptd); slurmstepd, whose parent is init, and the jobs' processes are not.
bool Cluster::only_daemons_left() const {
    std::set<pid_t> ours;
    for (const auto& [name, pid] : daemons) ours.insert(pid);
    for (pid_t pid : processes_with_conf(conf))
        if (!ours.count(pid) && !ours.count(parent_of(pid))) return false;
    return true;
}

// Cancels the jobs and lets their processes end, stops slurmd, slurmctld and munged (SIGTERM,
// then SIGKILL after 30 s), kills whatever else of the cluster is left, checks that nothing is,
// removes the folder and ends the guard.
void Cluster::stop() {
    if (dir.empty()) return;
    if (!jobs.empty()) {
        std::string ids;
        for (const std::string& j : jobs) ids += " " + j;
        run(tool("scancel") + ids);
        // 30 s: a cancelled job's processes end within a second or two.
        const auto end = Clock::now() + std::chrono::seconds(30);
        while (!only_daemons_left() && Clock::now() < end) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    for (auto it = daemons.rbegin(); it != daemons.rend(); ++it) {
        const pid_t pid = it->second;
        if (pid <= 0) continue;
        kill(pid, SIGTERM);
        // 30 s: slurmctld saves its state and stops in about 2 s; munged and slurmd at once.
        const auto end = Clock::now() + std::chrono::seconds(30);
        while (waitpid(pid, nullptr, WNOHANG) == 0) {
            if (Clock::now() > end) kill(pid, SIGKILL), waitpid(pid, nullptr, 0);
            else std::this_thread::sleep_for(std::chrono::milliseconds(20));
        }
    }
    daemons.clear();
    for (pid_t pid : kill_processes_with_conf(conf))
        ADD_FAILURE() << "process " << pid << " of the cluster outlived it: " << test::read_text("/proc/" + std::to_string(pid) + "/cmdline");
    std::error_code ec;
    fs::remove_all(dir, ec);
    if (ec) ADD_FAILURE() << "cannot remove " << dir << ": " << ec.message();
    if (guard_pipe >= 0) close(guard_pipe), guard_pipe = -1;
    if (guard > 0) waitpid(guard, nullptr, 0), guard = -1;
    dir.clear();
}

// The end of every daemon's log and every job's output, for a failure message.
std::string Cluster::logs() const {
    std::string text;
    std::error_code ec;
    for (const std::string sub : {"log", "work"})
        for (const auto& f : fs::directory_iterator(dir + "/" + sub, ec))
            if (f.is_regular_file() && f.file_size() > 0 && (sub == "log" || f.path().extension() == ".out"))
                text += "---- " + f.path().string() + "\n" + tail_lines(test::read_text(f.path().string()), 15) + "\n";
    return text;
}

// ---- Jobs ------------------------------------------------------------------------------------

// JobState and ExitCode of every job `scontrol show job` lists for id (an array: one per task),
// keyed by ArrayTaskId ("" for a job that is not an array).
std::map<std::string, std::string> job_states(const Cluster& cluster, const std::string& id) {
    std::map<std::string, std::string> states;
    std::istringstream lines(cluster.run(tool("scontrol") + " show job -o " + id).output);
    auto field = [](const std::string& line, const std::string& key) {
        const size_t at = line.find(" " + key + "=");
        if (at == std::string::npos) return std::string();
        const size_t from = at + key.size() + 2;
        return line.substr(from, line.find(' ', from) - from);
    };
    for (std::string line; std::getline(lines, line);)
        if (line.rfind("JobId=", 0) == 0) states[field(line, "ArrayTaskId")] = field(line, "JobState") + " " + field(line, "ExitCode");
    return states;
}

// A state a job does not leave (squeue(1), "JOB STATE CODES").
bool finished(const std::string& state) {
    for (const char* s : {"COMPLETED", "FAILED", "CANCELLED", "TIMEOUT", "NODE_FAIL", "OUT_OF_MEMORY", "PREEMPTED", "BOOT_FAIL", "DEADLINE"})
        if (state.rfind(s, 0) == 0) return true;
    return false;
}

struct Submitted {
    std::string array, merge, error;
};

// Runs a submission in the work folder; the array's and the merge's job ids.
Submitted submit(Cluster& cluster, const std::string& name, const std::string& submission) {
    test::write_text(cluster.dir + "/work/" + name, submission);
    const auto r = cluster.run("sh " + name);
    Submitted s;
    std::istringstream lines(r.output);
    for (std::string line; std::getline(lines, line);) {
        if (line.rfind("array ", 0) == 0) s.array = line.substr(6);
        if (line.rfind("Submitted batch job ", 0) == 0) s.merge = line.substr(20);
    }
    for (const std::string& id : {s.array, s.merge})
        if (!id.empty()) cluster.jobs.push_back(id);
    if (r.exit_code != 0 || s.array.empty() || s.merge.empty()) s.error = name + " (exit " + std::to_string(r.exit_code) + "):\n" + r.output;
    return s;
}

// ---- Inputs and outputs ----------------------------------------------------------------------

// A class of four for examples/assignment: two right, one with Phong and Blinn-Phong swapped,
// one without its floor image; rendered at the assignment's 256 x 256.
void write_class(const std::string& root) {
    for (const char* scene : {"sphere", "floor", "two_lights", "low_poly"}) {
        auto s = import_scene(test::source_dir() + "/examples/assignment/scenes/" + scene + ".json");
        ASSERT_TRUE(s) << s.error().message;
        s->scene.camera.width = s->scene.camera.height = 256;
        RenderOptions swapped;
        swapped.mistakes.add(Mistake::swapped_model);
        for (const char* student : {"ana", "ben", "cho", "dan"}) {
            fs::create_directories(root + "/" + student);
            if (std::string(student) == "dan" && std::string(scene) == "floor") continue;
            const auto image = std::string(student) == "ben" ? render(s->scene, swapped).color : render(s->scene).color;
            ASSERT_TRUE(write_image(root + "/" + student + "/" + scene + ".png", image));
        }
    }
}

// Every file under dir, as a path relative to it.
std::set<std::string> files_under(const std::string& dir) {
    std::set<std::string> files;
    for (const auto& f : fs::recursive_directory_iterator(dir))
        if (f.is_regular_file()) files.insert(fs::relative(f.path(), dir).string());
    return files;
}

// Where two texts part, with some context of each: a failure message that stays readable for
// documents of hundreds of kilobytes.
std::string first_difference(const std::string& a, const std::string& b) {
    size_t at = 0;
    while (at < a.size() && at < b.size() && a[at] == b[at]) ++at;
    const size_t from = at < 80 ? 0 : at - 80;
    return "they part at byte " + std::to_string(at) + ":\n  merged: ..." + a.substr(from, 200) + "\n  single: ..." + b.substr(from, 200);
}

void expect_same_text(const std::string& merged, const std::string& single, const std::string& what) {
    EXPECT_TRUE(merged == single) << what << ": " << first_difference(merged, single);
}

// A merged crossval folder against the one-process run: crossval.json and index.html apart from
// times (as BatchRun.ShardsMergeIntoTheUnshardedRun compares them), the same files, each report
// apart from its seconds, the images and heat maps byte for byte; not the renderer's own files
// (files/), whose logs and PNGs carry the time of the run.
void expect_same_crossval(const std::string& merged, const std::string& single) {
    expect_same_text(test::crossval_doc_without_times(json::parse(test::read_text(merged + "/crossval.json"))).dump(2),
                     test::crossval_doc_without_times(json::parse(test::read_text(single + "/crossval.json"))).dump(2), "crossval.json");
    expect_same_text(test::crossval_page_without_times(test::read_text(merged + "/index.html")),
                     test::crossval_page_without_times(test::read_text(single + "/index.html")), "index.html");
    const std::set<std::string> files = files_under(single);
    EXPECT_EQ(files_under(merged), files);
    for (const std::string& f : files) {
        const std::string name = fs::path(f).filename().string();
        if (f.find("/files/") != std::string::npos || name == "crossval.json" || name == "index.html") continue;
        const std::string merged_text = test::read_text(merged + "/" + f), single_text = test::read_text(single + "/" + f);
        if (name != "report.json") {
            EXPECT_TRUE(merged_text == single_text) << f << " differs";
            continue;
        }
        json merged_report = json::parse(merged_text), single_report = json::parse(single_text);
        merged_report.erase("seconds"), single_report.erase("seconds");
        expect_same_text(merged_report.dump(1), single_report.dump(1), f);
    }
}

// ---- The test --------------------------------------------------------------------------------

// Both recipes at once on one node: crossval (4 scenes, POV-Ray) and grade (4 students) in 3
// shards each, the merges held by afterany; meanwhile one process of each runs the same inputs.
TEST(SlurmRecipe, ArraysMergedByTheDependencyEqualOneProcessRuns) {
    if (geteuid() != 0) GTEST_SKIP() << "slurmd starts jobs as their user and needs root";
    const std::vector<std::string> doc = code_pieces(test::read_text(test::source_dir() + "/docs/batch.md"));
    const std::string scenes_dir = test::source_dir() + "/reference_scenes/";
    std::string crossval_args;
    for (const char* s : {"lambert_sphere", "two_lights", "spot_light", "obj_mesh"}) crossval_args += sh_quoted(scenes_dir + s + ".json") + ' ';
    crossval_args += "--with povray";
    const std::string assignment = test::source_dir() + "/examples/assignment/assignment.toml";

    Cluster cluster;
    const std::string started = cluster.start();
    ASSERT_EQ(started, "") << cluster.logs();
    const std::string work = cluster.dir + "/work";
    for (const char* script : {"crossval-shard.sh", "crossval-merge.sh", "grade-shard.sh", "grade-merge.sh"}) {
        const std::string text = doc_script(doc, script);
        ASSERT_NE(text, "") << "docs/batch.md has no script starting \"#!/bin/sh\\n# " << script << ":\"";
        test::write_text(work + "/" + script, text);
    }
    ASSERT_NO_FATAL_FAILURE(write_class(work + "/class"));
    // 3 shards: 4 scenes and 4 students split 2 + 1 + 1, so shards of more than one and of one.
    const std::string cv_submission = test_submission(doc, "crossval-shard.sh", crossval_args, "--array=1-3");
    const std::string grade_submission = test_submission(doc, "grade-shard.sh", sh_quoted(assignment) + " class", "--array=1-3");
    ASSERT_NE(cv_submission, "") << "docs/batch.md has no `array=$(sbatch --parsable crossval-shard.sh ...)`";
    ASSERT_NE(grade_submission, "") << "docs/batch.md has no `array=$(sbatch --parsable grade-shard.sh ...)`";
    const Submitted cv = submit(cluster, "submit-crossval.sh", cv_submission);
    ASSERT_EQ(cv.error, "") << cluster.logs();
    const Submitted grades = submit(cluster, "submit-grade.sh", grade_submission);
    ASSERT_EQ(grades.error, "") << cluster.logs();

    // The same inputs in one process each, while the cluster works.
    const auto single_cv = cluster.run("phongref crossval " + crossval_args + " --out single-cv --quiet");
    ASSERT_EQ(single_cv.exit_code, 0) << single_cv.output;
    const auto single_grade = cluster.run("phongref grade " + sh_quoted(assignment) + " class --out single-grades --quiet");
    ASSERT_EQ(single_grade.exit_code, 0) << single_grade.output;

    // 300 s for both merges: the arrays and merges take about 20 s here, the rest is room for a
    // loaded machine; past it the job states and logs say where it stuck.
    const auto end = Clock::now() + std::chrono::seconds(300);
    auto merges_done = [&] { return finished(job_states(cluster, cv.merge)[""]) && finished(job_states(cluster, grades.merge)[""]); };
    while (!merges_done() && Clock::now() < end) std::this_thread::sleep_for(std::chrono::milliseconds(200));
    for (const auto& [what, id] : {std::pair{"crossval", cv}, std::pair{"grade", grades}}) {
        const auto tasks = job_states(cluster, id.array);
        EXPECT_EQ(tasks.size(), 3u) << what;
        for (const auto& [task, state] : tasks) EXPECT_EQ(state, "COMPLETED 0:0") << what << " shard " << task << "\n" << cluster.logs();
        EXPECT_EQ(job_states(cluster, id.merge)[""], "COMPLETED 0:0") << what << " merge\n" << cluster.logs();
    }
    ASSERT_TRUE(fs::exists(work + "/cv/crossval.json")) << cluster.logs();
    ASSERT_TRUE(fs::exists(work + "/grades/grades.json")) << cluster.logs();

    // Each shard ran its share: 2 + 1 + 1 scenes, as shard i of 3.
    for (int i = 1; i <= 3; ++i) {
        const json shard = json::parse(test::read_text(work + "/cv-shard" + std::to_string(i) + "/crossval.json"));
        EXPECT_EQ(shard["run"]["shard"], (json{{"index", i}, {"count", 3}}));
        EXPECT_EQ(shard["reports"].size(), i == 1 ? 2u : 1u) << i;
    }
    EXPECT_EQ(json::parse(test::read_text(work + "/cv/crossval.json"))["reports"].size(), 4u);
    expect_same_crossval(work + "/cv", work + "/single-cv");
    // The class: every file the same, byte for byte (grading records no time).
    const std::set<std::string> grade_files = files_under(work + "/single-grades");
    EXPECT_EQ(files_under(work + "/grades"), grade_files);
    for (const std::string& f : grade_files)
        expect_same_text(test::read_text(work + "/grades/" + f), test::read_text(work + "/single-grades/" + f), f);
    EXPECT_EQ(json::parse(test::read_text(work + "/grades/grades.json"))["students"].size(), 4u);
}

}  // namespace
}  // namespace phongref
