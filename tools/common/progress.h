// A progress bar on stderr for the tools' long runs (dfp-bench, dfp-batch):
// drawn only when stderr is a terminal, so logs and pipes get nothing.
#pragma once

#include <unistd.h>

#include <cstdio>
#include <string>

namespace dfp::cli {

class Progress {
 public:
  explicit Progress(long total) : total_(total), on_(isatty(fileno(stderr)) != 0) {}
  bool on() const { return on_; }
  // `label` and `extra` (e.g. "41.2 plans/s") beside the bar.
  void update(const std::string& label, long done, const std::string& extra = "") {
    if (!on_ || total_ <= 0) return;
    const int pct = int(100 * done / total_);
    if (pct == last_ && done != total_) return;
    last_ = pct;
    const int width = 30, fill = int(width * done / total_);
    std::fprintf(stderr, "\r%-16.16s [%s%s] %3d%% %ld/%ld %s", label.c_str(),
                 std::string(std::size_t(fill), '#').c_str(), std::string(std::size_t(width - fill), '-').c_str(), pct,
                 done, total_, extra.c_str());
    std::fflush(stderr);
  }
  void done() {
    if (on_) std::fprintf(stderr, "\r%*s\r", 100, "");
  }

 private:
  long total_;
  bool on_;
  int last_ = -1;
};

}  // namespace dfp::cli
