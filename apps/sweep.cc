// discsim sweep and merge: grids of flights, streamed to disk, resumable and shardable.
#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <charconv>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include "apps/cli/option_message.h"
#include "apps/common/json_keys.h"
#include "apps/common/track_csv.h"
#include "apps/discsim.h"
#include "apps/sim_plots.h"
#include "core/atomic_output.h"
#include "core/error.h"
#include "core/format.h"
#include "core/version.h"
#include "model/batch_simulate.h"

namespace disc {
namespace {

// Loop order, outermost first (thesis: Table[..., {φ}, {ω}, {β}] per height; speed innermost).
struct Axis {
  const char* name;    // column name
  const char* option;  // CLI option
  std::string spec;
  std::vector<double> values;
};

struct Grid {
  std::vector<Axis> axes;  // height, phi, spin, beta, speed
  long size() const {
    long n = 1;
    for (const Axis& a : axes) n *= static_cast<long>(a.values.size());
    return n;
  }
  // Values of every axis at a flat index.
  std::vector<double> At(long index) const {
    std::vector<double> v(axes.size());
    for (int i = static_cast<int>(axes.size()) - 1; i >= 0; --i) {
      const long n = static_cast<long>(axes[i].values.size());
      v[i] = axes[i].values[index % n];
      index /= n;
    }
    return v;
  }
};

const char* const kColumns[] = {"index",       keys::kPhi0,        keys::kBeta0, keys::kSpin,
                                keys::kHeight, keys::kLaunchSpeed, "landed",     "flight_time_s",
                                "range_m",     "downrange_m",      "lateral_m",  "apex_height_m",
                                "status"};
constexpr int kNumColumns = 13;

// Above a billion flights (days on a cluster at ~10^4 flights/s per core) a grid is a typo.
constexpr double kMaxFlights = 1e9;

Grid MakeGrid(const SweepOptions& o, const FlightSpec& base) {
  auto axis = [](const char* name, const char* option, const std::string& spec, double dflt) {
    Axis a{name, option, spec, {}};
    if (spec.empty()) {
      a.spec = FormatDouble(dflt);
      a.values = {dflt};
    } else {
      a.values = ParseGrid(spec, option);
    }
    return a;
  };
  Grid g;
  g.axes.push_back(axis(keys::kHeight, "height", o.height_m, base.launch.height_m));
  g.axes.push_back(axis(keys::kPhi0, "phi-deg", o.phi_deg, base.launch.phi0_rad / kDegToRad));
  g.axes.push_back(axis(keys::kSpin, "spin-hz", o.spin_hz, base.model.disc.spin_hz));
  g.axes.push_back(axis(keys::kBeta0, "beta-deg", o.beta_deg, base.launch.beta_rad / kDegToRad));
  g.axes.push_back(axis(keys::kLaunchSpeed, "speed", o.speed_m_s, base.launch.speed_m_s));
  // The product of the axis sizes, refused before it overflows a long (or takes years).
  double flights = 1;
  std::string sizes;
  for (const Axis& a : g.axes) {
    flights *= static_cast<double>(a.values.size());
    sizes += (sizes.empty() ? "" : " x ") + std::to_string(a.values.size());
  }
  if (flights > kMaxFlights) {
    throw InvalidArgument("the grid has " + FormatSig(flights, 4) + " flights (" + sizes +
                          "): too many, at most " + FormatSig(kMaxFlights, 4) +
                          " in one sweep; use coarser steps");
  }
  // Validate every grid value through the model's own rules before any work starts.
  for (const Axis& a : g.axes) {
    for (double v : a.values) {
      FlightSpec s = base;
      const std::string n = a.name;
      if (n == keys::kHeight) s.launch.height_m = v;
      if (n == keys::kSpin) s.model.disc.spin_hz = v;
      if (n == keys::kBeta0) s.launch.beta_rad = v * kDegToRad;
      if (n == keys::kLaunchSpeed) s.launch.speed_m_s = v;
      try {
        s.Validate();
      } catch (const InvalidArgument& e) {
        // Restate the model's rule for the grid value as typed, in the option's units.
        std::string field, rule;
        double si = 0;
        if (!cli::SplitFieldMessage(e.what(), &field, &si, &rule)) rule = e.what();
        const bool degrees = n == keys::kBeta0 || n == keys::kPhi0;
        throw InvalidArgument(
            cli::OptionMessage("--" + std::string(a.option), FormatDouble(v), rule, degrees) +
            " (in grid '" + a.spec + "')");
      }
    }
  }
  return g;
}

void ParseShard(const std::string& s, long* k, long* n) {
  const auto slash = s.find('/');
  double a = 0, b = 0;
  if (slash == std::string::npos || !ParseFiniteDouble(s.substr(0, slash), &a) ||
      !ParseFiniteDouble(s.substr(slash + 1), &b) || a != std::floor(a) || b != std::floor(b) ||
      b < 1 || a < 1 || a > b) {
    throw InvalidArgument("--shard '" + s + "': expected K/N with 1 <= K <= N");
  }
  *k = static_cast<long>(a);
  *n = static_cast<long>(b);
}

using Meta = std::vector<std::pair<std::string, std::string>>;

// Metadata that must agree between a partial file and a resumed run, or between shards.
Meta IdentityMeta(const Grid& g, const Meta& params) {
  Meta m;
  for (const Axis& a : g.axes) {
    m.emplace_back(std::string("grid_") + a.name,
                   a.spec + " (" + std::to_string(a.values.size()) + " values)");
  }
  m.emplace_back("grid_order", std::string(keys::kHeight) + ", " + keys::kPhi0 + ", " +
                                   keys::kSpin + ", " + keys::kBeta0 + ", " + keys::kLaunchSpeed +
                                   " (last fastest)");
  m.emplace_back("grid_size", std::to_string(g.size()));
  for (const auto& kv : params) m.push_back(kv);
  return m;
}

// One row of the sweep CSV appended to `out`: index, landed and status as integers, every other
// column the shortest text that reads back to the value (FormatDouble). Written with
// std::to_chars into the string's own storage: a sweep formats a row per flight.
void AppendRowText(const std::vector<double>& r, std::string* out) {
  char buf[32 * kNumColumns];
  char* p = buf;
  char* const end = buf + sizeof buf;
  for (std::size_t j = 0; j < r.size(); ++j) {
    if (j) *p++ = ',';
    const double v = r[j];
    if (j == 0 || j == 6 || j == 12) {
      p = std::to_chars(p, end, static_cast<long>(v)).ptr;
    } else if (std::isfinite(v)) {
      p = std::to_chars(p, end, v).ptr;
    } else {
      const std::string t = FormatDouble(v);  // nan, inf, -inf
      p = std::copy(t.begin(), t.end(), p);
    }
  }
  *p++ = '\n';
  out->append(buf, p);
}

std::string RowText(const std::vector<double>& r) {
  std::string s;
  AppendRowText(r, &s);
  return s;
}

std::string Header() {
  std::string s;
  for (int j = 0; j < kNumColumns; ++j) s += (j ? "," : "") + std::string(kColumns[j]);
  return s + "\n";
}

// Drops a trailing partial line (a run killed mid-write) so the file ends with '\n'.
void TruncateToLastNewline(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string content((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto nl = content.find_last_of('\n');
  const std::size_t keep = nl == std::string::npos ? 0 : nl + 1;
  if (keep != content.size()) std::filesystem::resize_file(path, keep);
}

std::string MetaValue(const Meta& m, const std::string& key) {
  for (const auto& kv : m) {
    if (kv.first == key) return kv.second;
  }
  return "";
}

// Compares identity metadata; returns the first differing key or "".
std::string FirstDifference(const Meta& want, const TrackTable& have) {
  for (const auto& kv : want) {
    if (have.Meta(kv.first, "<missing>") != kv.second) return kv.first;
  }
  return "";
}

// OUT.lock: held (flock) by the one sweep writing OUT and OUT.partial, removed when it ends. The
// kernel drops the lock when its process dies, so a lock file left by a killed sweep is stale
// and taken over. The file holds the writer's pid, for the message.
class OutputLock {
 public:
  explicit OutputLock(const std::string& out) : path_(out + ".lock") {
    for (;;) {
      fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
      if (fd_ < 0) throw InputError(path_, 0, "cannot create the sweep's lock file");
      if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
        char buf[32] = {0};
        const ssize_t n = ::pread(fd_, buf, sizeof buf - 1, 0);
        ::close(fd_);
        fd_ = -1;
        std::string pid = n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : "";
        while (!pid.empty() && (pid.back() == '\n' || pid.back() == ' ')) pid.pop_back();
        throw Error("another sweep is writing " + out + (pid.empty() ? "" : " (pid " + pid + ")") +
                    "; wait for it to finish, or stop it and rerun with --resume (lock " + path_ +
                    ")");
      }
      // Locked; but the holder before us may have removed the file meanwhile: lock the file
      // that is at the path, or try again.
      struct stat a, b;
      if (::fstat(fd_, &a) == 0 && ::stat(path_.c_str(), &b) == 0 && a.st_ino == b.st_ino &&
          a.st_dev == b.st_dev) {
        break;
      }
      ::close(fd_);
    }
    const std::string pid = std::to_string(::getpid()) + "\n";
    if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, pid.data(), pid.size(), 0) < 0) {
      // The pid is only for the message; the lock holds without it.
    }
  }
  ~OutputLock() {
    ::unlink(path_.c_str());  // before the unlock: a waiting sweep then sees another file
    ::close(fd_);
  }
  OutputLock(const OutputLock&) = delete;
  OutputLock& operator=(const OutputLock&) = delete;

 private:
  std::string path_;
  int fd_ = -1;
};

// True when `path` holds no finished flight: no header row, or nothing after it (a sweep killed
// in its first milliseconds). Only comment lines and the header may precede the first row.
bool HoldsNoFlight(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  int non_comment = 0;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (++non_comment > 1) return false;
  }
  return true;
}

std::atomic<bool> g_interrupted{false};
extern "C" void OnSigint(int) { g_interrupted = true; }

class Progress {
 public:
  Progress(long total, bool enabled, std::ostream& err)
      : total_(total),
        enabled_(enabled),
        tty_(isatty(2)),
        err_(err),
        start_(std::chrono::steady_clock::now()),
        last_(start_) {}
  void Update(long done, bool final = false) {
    if (!enabled_) return;
    const auto now = std::chrono::steady_clock::now();
    const double since = std::chrono::duration<double>(now - last_).count();
    if (!final && since < (tty_ ? 0.25 : 10.0)) return;
    last_ = now;
    const double el = std::chrono::duration<double>(now - start_).count();
    const double rate = el > 0 ? done / el : 0;
    const double frac = total_ > 0 ? static_cast<double>(done) / total_ : 1;
    const int w = 30, filled = static_cast<int>(frac * w);
    std::ostringstream os;
    os << "[" << std::string(filled, '#') << std::string(w - filled, '.') << "] " << std::fixed
       << std::setprecision(1) << 100 * frac << "% " << done << "/" << total_ << "  "
       << std::setprecision(0) << rate << " flights/s  elapsed " << FormatDuration(el) << "  ETA "
       << FormatDuration(rate > 0 ? (total_ - done) / rate : -1);
    if (tty_) {
      err_ << "\r" << os.str() << (final ? "\n" : "") << std::flush;
    } else {
      err_ << os.str() << "\n" << std::flush;
    }
  }

 private:
  long total_;
  bool enabled_, tty_;
  std::ostream& err_;
  std::chrono::steady_clock::time_point start_, last_;
};

// Writes the finished sweep: rows sorted by index, atomically; then the best-phi summary.
// `lines` is empty, or holds the text of every row (RowText), in the order of `rows`.
void Finish(const std::string& out_path, const Meta& meta, std::vector<std::vector<double>> rows,
            std::vector<std::string> lines, std::ostream& out) {
  auto by_index = [](const auto& a, const auto& b) { return a[0] < b[0]; };
  if (!std::is_sorted(rows.begin(), rows.end(), by_index)) {
    // Texts are passed for rows already in order only (RunSweep places rows by index).
    lines.clear();
    std::sort(rows.begin(), rows.end(), by_index);
  }
  {
    AtomicFile f(out_path);
    std::string text;
    for (const auto& kv : meta) text += "# " + kv.first + ": " + kv.second + "\n";
    text += Header();
    // Written in pieces of about a megabyte: one copy of the text, not one per row.
    for (std::size_t i = 0; i < rows.size(); ++i) {
      if (lines.empty()) {
        AppendRowText(rows[i], &text);
      } else {
        text += lines[i];
      }
      if (text.size() > (1u << 20)) {
        f.stream().write(text.data(), static_cast<std::streamsize>(text.size()));
        text.clear();
      }
    }
    f.stream().write(text.data(), static_cast<std::streamsize>(text.size()));
    f.Commit();
  }
  // Best phi per (beta0, spin, height, speed), MODEL.md §8: scan phi upwards, take the first
  // strict maximum of range; the running maximum starts at 0 so failures never win. Scanning in
  // index order instead: the longest range wins, a tie the smaller phi, then the smaller index
  // (what a stable scan by ascending phi keeps), with no sort of the rows.
  std::map<std::tuple<double, double, double, double>, std::pair<double, double>> best;
  std::map<std::tuple<double, double, double, double>, long> failures;
  for (const std::vector<double>& r : rows) {
    const auto key = std::make_tuple(r[3], r[4], r[5], r[2]);  // spin, height, speed, beta
    auto it = best.find(key);
    if (it == best.end()) it = best.emplace(key, std::make_pair(0.0, std::nan(""))).first;
    const double range = r[6] == 1 ? r[8] : -1;
    if (range < 0) ++failures[key];
    auto& [best_range, best_phi] = it->second;
    if (range > best_range || (range == best_range && range > 0 && r[1] < best_phi)) {
      best_range = range;
      best_phi = r[1];
    }
  }
  const std::string best_path = BestPhiPath(out_path);
  AtomicFile f(best_path);
  f.stream() << "# format: discflight-best-phi 1\n# source: " << out_path
             << "\n# rule: first strict maximum of range scanning phi0 upwards (MODEL.md §8); "
                "failures never win\n";
  for (const auto& kv : meta) {
    if (kv.first.rfind("grid_", 0) == 0 || kv.first == "model" || kv.first == "preset") {
      f.stream() << "# " << kv.first << ": " << kv.second << "\n";
    }
  }
  f.stream() << keys::kBeta0 << "," << keys::kSpin << "," << keys::kHeight << ","
             << keys::kLaunchSpeed << ",best_phi0_deg,max_range_m,failures\n";
  double top = -1, top_phi = 0, top_beta = 0, top_spin = 0, top_h = 0;
  for (const auto& [key, v] : best) {
    const auto [spin, h, speed, beta] = key;
    f.stream() << FormatDouble(beta) << "," << FormatDouble(spin) << "," << FormatDouble(h) << ","
               << FormatDouble(speed) << ","
               << (std::isnan(v.second) ? "nan" : FormatDouble(v.second)) << ","
               << FormatDouble(v.first) << "," << failures[key] << "\n";
    if (v.first > top) {
      top = v.first;
      top_phi = v.second;
      top_beta = beta;
      top_spin = spin;
      top_h = h;
    }
  }
  f.Commit();
  long nfail = 0;
  for (const auto& kv : failures) nfail += kv.second;
  out << "sweep: " << rows.size() << " flights in " << out_path << " (" << nfail
      << " without landing or failed)\n";
  out << "best phi0 per (beta0, spin, height, speed): " << best_path << " (" << best.size()
      << " rows)\n";
  if (top > 0) {
    out << "longest flight: range " << FormatDouble(std::round(top * 1e4) / 1e4) << " m at phi0 "
        << FormatDouble(top_phi) << " deg, beta0 " << FormatDouble(top_beta) << " deg, spin "
        << FormatDouble(top_spin) << " Hz, height " << FormatDouble(top_h) << " m\n";
  }
}

// The flight at a flat index of the grid.
FlightSpec SpecAt(const Grid& grid, const FlightSpec& base, long idx) {
  const std::vector<double> v = grid.At(idx);  // height, phi, spin, beta, speed
  FlightSpec s = base;
  s.launch.height_m = v[0];
  s.launch.phi0_rad = v[1] * kDegToRad;
  s.model.disc.spin_hz = v[2];
  s.launch.beta_rad = v[3] * kDegToRad;
  s.launch.speed_m_s = v[4];
  return s;
}

// One flight of the grid as a row of the sweep CSV (kColumns).
std::vector<double> RowOf(const Grid& grid, long idx, const FlightResult& r) {
  const std::vector<double> v = grid.At(idx);
  const double status = r.landed ? 0 : (r.status.rfind("no landing", 0) == 0 ? 1 : 2);
  return {static_cast<double>(idx),
          v[1],
          v[3],
          v[2],
          v[0],
          v[4],
          r.landed ? 1.0 : 0.0,
          r.flight_time_s,
          r.range_m,
          r.downrange_m,
          r.lateral_m,
          r.apex_height_m,
          status};
}

// The model, integrator and grid of a sweep, checked as RunSweep checks them.
struct SweepSetup {
  FlightSpec base;
  IntegratorOptions io;
  Grid grid;
  bool batched = true;                // lanes of model/batch_simulate.h, else one by one
  std::vector<std::string> warnings;  // from the setup (e.g. a coefficient file's model)
};
SweepSetup PrepareSweep(const SweepOptions& o) {
  SweepSetup p;
  p.base = BuildSpec(o.setup, &p.warnings);
  p.io = BuildIntegrator(o.setup);
  if (p.base.launch.use_normal) {
    throw InvalidArgument("--normal cannot be combined with a sweep over phi0; use angles");
  }
  p.grid = MakeGrid(o, p.base);
  p.batched = !o.per_flight && p.io.kind == IntegratorKind::kRungeKutta;
  return p;
}

// How the flights were integrated, for the file's metadata (resume and merge compare it).
std::string LanesMeta(const SweepSetup& p) {
  return p.batched
             ? std::to_string(BatchLanes()) + " (flights side by side, model/batch_simulate.h)"
             : "1 (one flight at a time)";
}

// One worker of a sweep: takes chunks of positions in `todo` from `take(&start, &end)` until it
// returns false, emits every finished flight as emit(position, row) and calls flushed(n) after
// about every chunk's worth of n rows. Batched, the lanes pull flights across chunk ends, so they
// stay full until the work runs out.
void FlyPositions(const SweepSetup& p, const std::vector<long>& todo,
                  const std::function<bool(long*, long*)>& take,
                  const std::function<void(long, std::vector<double>&&)>& emit,
                  const std::function<void(long)>& flushed) {
  constexpr long kFlushEvery = 16;
  if (!p.batched) {
    long start = 0, end = 0;
    while (take(&start, &end)) {
      for (long j = start; j < end; ++j) {
        const FlightResult r = Simulate(SpecAt(p.grid, p.base, todo[j]), p.io);
        emit(j, RowOf(p.grid, todo[j], r));
      }
      flushed(end - start);
    }
    return;
  }
  long start = 0, end = 0, pending = 0;
  auto next = [&](FlightSpec* spec, long* tag) {
    if (start == end && !take(&start, &end)) return false;
    *tag = start;
    *spec = SpecAt(p.grid, p.base, todo[start++]);
    return true;
  };
  auto done = [&](long j, FlightResult&& r) {
    emit(j, RowOf(p.grid, todo[j], r));
    if (++pending >= kFlushEvery) {
      flushed(pending);
      pending = 0;
    }
  };
  SimulateBatch(p.base.formulation, p.io, next, done);
  if (pending > 0) flushed(pending);
}

}  // namespace

std::vector<std::string> SweepColumns() { return {std::begin(kColumns), std::end(kColumns)}; }

SweepTable ComputeSweep(const SweepOptions& o,
                        const std::function<bool(long done, long total)>& keep_going) {
  const SweepSetup p = PrepareSweep(o);
  long shard_k, shard_n;
  ParseShard(o.shard, &shard_k, &shard_n);
  if (o.threads < 0) throw InvalidArgument("--threads must be >= 0");
  std::vector<long> todo;
  for (long i = shard_k - 1; i < p.grid.size(); i += shard_n) todo.push_back(i);
  const long total = static_cast<long>(todo.size());
  SweepTable table;
  table.columns = SweepColumns();
  table.rows.resize(todo.size());
  const int nthreads =
      o.threads > 0 ? o.threads : std::max(1u, std::thread::hardware_concurrency());
  std::atomic<long> next{0}, done{0};
  std::atomic<bool> stop{false};
  std::mutex mu;
  std::condition_variable workers_done;
  int finished = 0;
  std::exception_ptr worker_error;
  auto take = [&](long* start, long* end) {
    if (stop) return false;
    const long chunk = 16;
    *start = next.fetch_add(chunk);
    if (*start >= total) return false;
    *end = std::min(*start + chunk, total);
    return true;
  };
  auto emit = [&](long j, std::vector<double>&& row) { table.rows[j] = std::move(row); };
  auto flushed = [&](long n) { done += n; };
  auto worker = [&]() {
    try {
      FlyPositions(p, todo, take, emit, flushed);
    } catch (...) {
      std::lock_guard<std::mutex> lock(mu);
      if (!worker_error) worker_error = std::current_exception();
      stop = true;
    }
    std::lock_guard<std::mutex> lock(mu);
    ++finished;
    workers_done.notify_all();
  };
  std::vector<std::thread> pool;
  for (int i = 0; i < nthreads; ++i) pool.emplace_back(worker);
  // The calling thread only watches: keep_going may take a lock (the Python GIL) the workers
  // never need.
  {
    std::unique_lock<std::mutex> lock(mu);
    while (finished < nthreads) {
      lock.unlock();
      if (keep_going && !stop && !keep_going(done, total)) stop = true;
      lock.lock();
      workers_done.wait_for(lock, std::chrono::milliseconds(20),
                            [&] { return finished == nthreads; });
    }
  }
  for (auto& t : pool) t.join();
  if (worker_error) std::rethrow_exception(worker_error);
  if (keep_going) keep_going(done, total);
  if (done < total) {
    table.interrupted = true;
    table.rows.erase(std::remove_if(table.rows.begin(), table.rows.end(),
                                    [](const std::vector<double>& r) { return r.empty(); }),
                     table.rows.end());
  }
  return table;
}

std::string BestPhiPath(const std::string& sweep_csv) {
  std::string base = sweep_csv;
  if (base.size() > 4 && base.substr(base.size() - 4) == ".csv") base.resize(base.size() - 4);
  return base + "_best_phi.csv";
}

int RunSweep(const SweepOptions& o, std::ostream& out, std::ostream& err) {
  const SweepSetup setup = PrepareSweep(o);
  for (const std::string& w : setup.warnings) err << "discsim: warning: " << w << "\n";
  const FlightSpec& base = setup.base;
  const IntegratorOptions& io = setup.io;
  const Grid& grid = setup.grid;
  long shard_k, shard_n;
  ParseShard(o.shard, &shard_k, &shard_n);
  if (o.out.empty()) throw InvalidArgument("--out: an output file is required");
  if (o.threads < 0) throw InvalidArgument("--threads must be >= 0");
  if (!o.plot_prefix.empty()) o.plot.Validate();

  Meta params = DescribeSetup(o.setup, base, io);
  // Swept quantities vary per row; keep their base values out of the header to avoid confusion.
  const std::set<std::string> swept = {keys::kHeight, keys::kPhi0, keys::kSpin, keys::kBeta0,
                                       keys::kLaunchSpeed};
  Meta fixed;
  for (const auto& kv : params) {
    if (!swept.count(kv.first)) fixed.push_back(kv);
  }
  fixed.emplace_back("lanes", LanesMeta(setup));
  Meta identity = IdentityMeta(grid, fixed);
  identity.emplace_back("shard", std::to_string(shard_k) + "/" + std::to_string(shard_n));
  Meta meta = {{"format", "discflight-sweep 1"},
               {"tool", "discsim sweep"},
               {"version", disc::Version()},
               {"command", o.command_line}};
  for (const auto& kv : identity) meta.push_back(kv);

  // Indices of this shard.
  std::vector<long> todo;
  for (long i = shard_k - 1; i < grid.size(); i += shard_n) todo.push_back(i);
  const long shard_total = static_cast<long>(todo.size());

  const std::string partial = o.out + ".partial";
  const OutputLock output_lock(o.out);  // before the partial file is looked at
  // Rows and their text by position in the shard (grid index = shard_k - 1 + position * shard_n),
  // so the workers fill them without a lock and they end sorted by index.
  std::vector<std::vector<double>> rows(static_cast<std::size_t>(shard_total));
  std::vector<std::string> lines(static_cast<std::size_t>(shard_total));
  auto position = [&](long idx) {
    return static_cast<std::size_t>((idx - (shard_k - 1)) / shard_n);
  };
  long done_count = 0;
  bool have_partial = std::filesystem::exists(partial);
  if (have_partial && o.resume) {
    TruncateToLastNewline(partial);
    if (HoldsNoFlight(partial)) {
      err << "discsim sweep: " << partial << " holds no finished flight; starting afresh\n";
      have_partial = false;
    }
  }
  if (have_partial && !o.resume) {
    throw InvalidArgument(partial +
                          " exists from an interrupted run: rerun with --resume to "
                          "finish it, or delete it to start over");
  }
  if (o.resume && have_partial) {
    const TrackTable t = ReadTrackCsv(partial);
    const std::string diff = FirstDifference(identity, t);
    if (!diff.empty()) {
      throw InputError(partial, 0,
                       "cannot resume: '" + diff + "' differs from this run (file: '" +
                           t.Meta(diff, "<missing>") + "', now: '" + MetaValue(identity, diff) +
                           "')");
    }
    if (static_cast<int>(t.columns.size()) != kNumColumns) {
      throw InputError(partial, 0, "cannot resume: unexpected columns");
    }
    std::set<long> done;
    for (std::size_t i = 0; i < t.rows.size(); ++i) {
      const long idx = static_cast<long>(t.rows[i][0]);
      if (idx < 0 || idx >= grid.size() || idx % shard_n != shard_k - 1) {
        throw InputError(partial, t.row_lines[i],
                         "index " + std::to_string(idx) + " is not a flight of this sweep");
      }
      if (!done.insert(idx).second) {
        throw InputError(partial, t.row_lines[i], "index " + std::to_string(idx) + " twice");
      }
      rows[position(idx)] = t.rows[i];
      lines[position(idx)] = RowText(t.rows[i]);
      ++done_count;
    }
    todo.erase(std::remove_if(todo.begin(), todo.end(), [&](long i) { return done.count(i) > 0; }),
               todo.end());
    err << "discsim sweep: resuming " << partial << ": " << done.size() << " of " << shard_total
        << " flights already done\n";
  } else if (o.resume && !have_partial && std::filesystem::exists(o.out)) {
    out << "sweep: " << o.out << " is already complete (no " << partial << "); nothing to do\n";
    return 0;
  }

  // Open the partial file for appending (create with metadata and header when new).
  {
    const bool fresh = !(o.resume && have_partial);
    std::ofstream f(partial, fresh ? std::ios::trunc : std::ios::app);
    if (!f) throw InputError(partial, 0, "cannot create sweep output");
    if (fresh) {
      for (const auto& kv : meta) f << "# " << kv.first << ": " << kv.second << "\n";
      f << Header();
    }
  }
  std::ofstream pf(partial, std::ios::app);
  if (!pf) throw InputError(partial, 0, "cannot open sweep output for appending");

  const int nthreads =
      o.threads > 0 ? o.threads : std::max(1u, std::thread::hardware_concurrency());
  std::atomic<long> next{0};
  std::mutex mu;
  Progress progress(shard_total, o.progress, err);
  g_interrupted = false;
  auto old_handler = std::signal(SIGINT, OnSigint);
  std::exception_ptr worker_error;
  auto worker = [&]() {
    std::string buffer;  // rows finished since the last flush, as text
    long pending = 0;
    auto flush = [&]() {
      std::lock_guard<std::mutex> lock(mu);
      pf << buffer << std::flush;
      done_count += pending;
      buffer.clear();
      pending = 0;
      progress.Update(done_count);
    };
    auto take = [&](long* start, long* end) {
      if (g_interrupted) return false;
      const long chunk = 16;
      *start = next.fetch_add(chunk);
      if (*start >= static_cast<long>(todo.size())) return false;
      *end = std::min<long>(*start + chunk, static_cast<long>(todo.size()));
      return true;
    };
    auto emit = [&](long j, std::vector<double>&& row) {
      const std::size_t pos = position(todo[j]);
      std::string& line = lines[pos];
      AppendRowText(row, &line);
      buffer += line;
      rows[pos] = std::move(row);
      ++pending;
    };
    try {
      FlyPositions(setup, todo, take, emit, [&](long) { flush(); });
    } catch (...) {
      std::lock_guard<std::mutex> lock(mu);
      worker_error = std::current_exception();
      g_interrupted = true;
    }
  };
  std::vector<std::thread> pool;
  for (int i = 0; i < nthreads; ++i) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  std::signal(SIGINT, old_handler);
  pf.close();
  if (worker_error) std::rethrow_exception(worker_error);
  if (g_interrupted) {
    progress.Update(done_count, true);
    err << "discsim sweep: interrupted; " << done_count << " of " << shard_total
        << " flights kept in " << partial << "; rerun the same command with --resume\n";
    return 1;
  }
  progress.Update(done_count, true);
  Finish(o.out, meta, std::move(rows), std::move(lines), out);
  std::filesystem::remove(partial);
  if (!o.plot_prefix.empty()) {
    for (const std::string& f : PlotSweep(o.out, o.plot_prefix, o.plot, err)) {
      out << "figure " << f << "\n";
    }
  }
  return 0;
}

int RunMerge(const MergeOptions& o, std::ostream& out, std::ostream&) {
  if (o.inputs.empty()) throw InvalidArgument("merge: no input files");
  std::vector<TrackTable> tables;
  for (const std::string& p : o.inputs) {
    if (p == o.out) throw InvalidArgument("merge: output " + o.out + " is also an input");
    tables.push_back(ReadTrackCsv(p));
    if (tables.back().Meta("format") != "discflight-sweep 1") {
      throw InputError(p, 0, "not a discsim sweep file (no '# format: discflight-sweep 1')");
    }
  }
  const TrackTable& first = tables.front();
  long n_shards = 0, k0 = 0;
  ParseShard(first.Meta("shard", "1/1"), &k0, &n_shards);
  const long grid_size = std::stol(first.Meta("grid_size", "0"));
  // Identity: every key of the first file except per-run ones must match in every other file.
  const std::set<std::string> per_run = {"command", "shard", "version", "tool"};
  std::map<long, std::string> owner;
  std::vector<std::vector<double>> rows;
  std::set<long> shards_seen;
  for (const TrackTable& t : tables) {
    for (const auto& kv : first.metadata) {
      if (per_run.count(kv.first)) continue;
      if (t.Meta(kv.first, "<missing>") != kv.second) {
        throw InputError(
            t.source, 0,
            "does not belong to the sweep of " + first.source + ": '" + kv.first + "' differs");
      }
    }
    long k, n;
    ParseShard(t.Meta("shard", "1/1"), &k, &n);
    if (n != n_shards) throw InputError(t.source, 0, "shard count differs from " + first.source);
    if (!shards_seen.insert(k).second) {
      throw InputError(t.source, 0,
                       "shard " + std::to_string(k) + "/" + std::to_string(n) + " given twice");
    }
    if (static_cast<int>(t.columns.size()) != kNumColumns) {
      throw InputError(t.source, 0, "unexpected columns");
    }
    for (std::size_t i = 0; i < t.rows.size(); ++i) {
      const long idx = static_cast<long>(t.rows[i][0]);
      if (idx < 0 || idx >= grid_size) {
        throw InputError(t.source, t.row_lines[i],
                         "index " + std::to_string(idx) + " off the grid");
      }
      auto [it, fresh] = owner.emplace(idx, t.source);
      if (!fresh) {
        throw InputError(t.source, t.row_lines[i],
                         "flight " + std::to_string(idx) + " is also in " + it->second);
      }
      rows.push_back(t.rows[i]);
    }
  }
  if (static_cast<long>(owner.size()) != grid_size) {
    std::ostringstream os;
    os << "merge: " << grid_size - static_cast<long>(owner.size()) << " of " << grid_size
       << " flights missing (first missing index";
    long shown = 0;
    for (long i = 0; i < grid_size && shown < 5; ++i) {
      if (!owner.count(i)) {
        os << (shown ? ", " : " ") << i;
        ++shown;
      }
    }
    os << "; shards present:";
    for (long k : shards_seen) os << " " << k << "/" << n_shards;
    os << ")";
    throw InvalidArgument(os.str());
  }
  Meta meta;
  for (const auto& kv : first.metadata) {
    if (kv.first == "shard") {
      meta.emplace_back("shard", "1/1");
      meta.emplace_back("merged_from",
                        std::to_string(tables.size()) + " shards of " + std::to_string(n_shards));
    } else if (kv.first == "tool") {
      meta.emplace_back("tool", "discsim sweep (merged by discsim merge)");
    } else {
      meta.push_back(kv);
    }
  }
  Finish(o.out, meta, std::move(rows), {}, out);
  return 0;
}

}  // namespace disc
