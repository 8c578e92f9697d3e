#include "core/output.h"

#include <algorithm>
#include <cerrno>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <mutex>

#include "core/error_kinds.h"

namespace serdp {

namespace fs = std::filesystem;

namespace {
// The path with symlinks and .. resolved as far as it exists (the rest appended).
fs::path Resolved(const fs::path& p) {
  std::error_code ec;
  fs::path r = fs::weakly_canonical(fs::absolute(p, ec), ec);
  return ec ? p.lexically_normal() : r;
}

bool Inside(const fs::path& child, const fs::path& dir) {
  std::string d = dir.string();
  while (d.size() > 1 && d.back() == '/') d.pop_back();
  return child.string().rfind(d + "/", 0) == 0;
}
}  // namespace

void CheckOutput(const fs::path& output, OutputKind kind, bool force, const std::vector<fs::path>& inputs,
                 std::string_view what) {
  const fs::path out = Resolved(output);
  for (const auto& in : inputs) {
    std::error_code exists_ec;
    if (in.empty() || !fs::exists(in, exists_ec)) continue;  // a name ("tank"), or nothing to overwrite
    const fs::path i = Resolved(in);
    if (i == out || (kind == OutputKind::kFolder && Inside(i, out)))
      throw InvalidArgument(std::string(what) + " " + output.string() + " would overwrite the input " + in.string() +
                            " (choose another output)");
  }
  std::error_code ec;
  const auto st = fs::symlink_status(output, ec);
  if (ec || !fs::exists(st)) return;
  if (force) return;
  if (kind == OutputKind::kFolder && fs::is_directory(output, ec) && fs::is_empty(output, ec)) return;
  const bool dir = fs::is_directory(output, ec);
  throw CantCreateError(std::string(what) + " " + output.string() +
                        (dir ? " is a folder that is not empty" : " exists") +
                        ": refusing to overwrite it (give --force to replace)");
}

void WriteTextFile(const fs::path& path, std::string_view text) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) throw CantCreateError("cannot create " + path.string() + ": " + std::strerror(errno));
  const size_t n = std::fwrite(text.data(), 1, text.size(), f);
  const int werr = n == text.size() ? 0 : errno;
  const int flush = std::fflush(f);
  const int cerr = errno;
  const int close = std::fclose(f);
  if (n != text.size() || flush != 0 || close != 0)
    throw WriteError("writing " + path.string() + " failed: " + std::strerror(werr ? werr : cerr ? cerr : EIO));
}

void WriteStdout(std::string_view text) {
  const size_t n = std::fwrite(text.data(), 1, text.size(), stdout);
  if (n != text.size() || std::fflush(stdout) != 0 || std::ferror(stdout))
    throw WriteError(std::string("writing to stdout failed: ") + std::strerror(errno ? errno : EIO));
}

bool SleepUntil(std::chrono::steady_clock::time_point deadline, const std::stop_token& stop) {
  std::mutex m;
  std::condition_variable_any cv;
  std::unique_lock lock(m);
  cv.wait_until(lock, stop, deadline, [] { return false; });
  return !stop.stop_requested();
}

PaceVerdict PaceFrame(std::chrono::steady_clock::time_point start, double offset_s, double period_s, bool first,
                      const std::stop_token& stop) {
  using Clock = std::chrono::steady_clock;
  auto span = [](double s) { return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s)); };
  const auto due = start + span(offset_s);
  const auto now = Clock::now();
  if (!first && now > due + span(std::max(period_s, 1e-3))) return PaceVerdict::kStale;
  if (now < due && !SleepUntil(due, stop)) return PaceVerdict::kStopped;
  return PaceVerdict::kDue;
}

}  // namespace serdp
