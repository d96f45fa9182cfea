// A small command-line reader shared by the tools: "--name value" and
// "--flag" options, with errors that name the option.
//
// Numbers are parsed strictly (parse_integer, parse_number): the whole text
// is one number within the range the caller states; a value out of range or
// with trailing characters is an std::invalid_argument naming the option and
// the range, never a wrapped or truncated value.
#pragma once

#include <charconv>
#include <cstdio>
#include <limits>
#include <map>
#include <set>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

namespace dfp::cli {

// Bounds the tools share: a seed (PlanOptions::seed is 64-bit; the flags take
// its lower half), a value that must fit a float.
inline constexpr long long kMaxSeed = std::numeric_limits<long long>::max();
inline constexpr double kFloatMax = std::numeric_limits<float>::max();

// "1 .. 64", "0 .. 1e+06": a range as the errors print it.
inline std::string range_str(double lo, double hi) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.9g .. %.9g", lo, hi);
  return buf;
}
inline std::string range_str(long long lo, long long hi) { return std::to_string(lo) + " .. " + std::to_string(hi); }

// `text` as an integer in [lo, hi]; `what` names it in the error ("option --steps").
inline long long parse_integer(const std::string& text, const std::string& what, long long lo, long long hi) {
  long long x = 0;
  const char* end = text.data() + text.size();
  const auto [p, ec] = std::from_chars(text.data(), end, x, 10);
  if (text.empty() || ec != std::errc() || p != end || x < lo || x > hi)
    throw std::invalid_argument(what + " expects an integer in " + range_str(lo, hi) + ", got '" + text + "'");
  return x;
}

// `text` as a number in [lo, hi] (NaN is never in range; infinities only if
// a bound is infinite).
inline double parse_number(const std::string& text, const std::string& what, double lo, double hi) {
  double x = 0;
  const char* end = text.data() + text.size();
  const auto [p, ec] = std::from_chars(text.data(), end, x);
  if (text.empty() || ec != std::errc() || p != end || !(x >= lo && x <= hi))
    throw std::invalid_argument(what + " expects a number in " + range_str(lo, hi) + ", got '" + text + "'");
  return x;
}

// "0,1": CPU numbers for --cores, each 0 .. 1023 (`what` names the option).
inline std::vector<int> parse_cpu_list(const std::string& text, const std::string& what) {
  std::vector<int> v;
  for (std::size_t i = 0; i < text.size();) {
    std::size_t j = text.find(',', i);
    if (j == std::string::npos) j = text.size();
    v.push_back(int(parse_integer(text.substr(i, j - i), what + " (CPU numbers like 0,1)", 0, 1023)));
    i = j + 1;
  }
  return v;
}

class Args {
 public:
  // `flags` take no value; every other "--x" takes one.
  Args(int argc, char** argv, std::set<std::string> flags) : flags_(std::move(flags)) {
    for (int i = 1; i < argc; ++i) {
      std::string a = argv[i];
      const bool short_opt = a.size() == 2 && a[0] == '-' && a[1] != '-';  // "-o"
      if (a.rfind("--", 0) != 0 && !short_opt) {
        positional_.push_back(a);
        continue;
      }
      std::string name = a.substr(short_opt ? 1 : 2), value;
      if (auto eq = name.find('='); eq != std::string::npos) {
        value = name.substr(eq + 1);
        name = name.substr(0, eq);
      } else if (!flags_.count(name)) {
        if (i + 1 >= argc) throw std::invalid_argument("option --" + name + " needs a value");
        value = argv[++i];
      }
      values_[name] = value;
      ordered_.emplace_back(name, value);
    }
  }
  // Every value of a repeatable option, in command-line order.
  std::vector<std::string> values(const std::string& n) const {
    std::vector<std::string> v;
    for (const auto& [k, x] : ordered_)
      if (k == n) v.push_back(x);
    return v;
  }
  bool has(const std::string& n) const { return values_.count(n) > 0; }
  std::string get(const std::string& n, const std::string& dflt = "") const {
    auto it = values_.find(n);
    return it == values_.end() ? dflt : it->second;
  }
  // The option's value in [lo, hi], or `dflt` when it is not given.
  long long integer(const std::string& n, long long dflt, long long lo, long long hi) const {
    return has(n) ? parse_integer(get(n), "option --" + n, lo, hi) : dflt;
  }
  double number(const std::string& n, double dflt, double lo, double hi) const {
    return has(n) ? parse_number(get(n), "option --" + n, lo, hi) : dflt;
  }
  const std::map<std::string, std::string>& all() const { return values_; }
  const std::vector<std::string>& positional() const { return positional_; }
  // Rejects any option not in `known`.
  void only(const std::set<std::string>& known) const {
    for (auto& [k, v] : values_)
      if (!known.count(k)) throw std::invalid_argument("unknown option --" + k);
  }

 private:
  std::set<std::string> flags_;
  std::map<std::string, std::string> values_;  // the last value of each option
  std::vector<std::pair<std::string, std::string>> ordered_;
  std::vector<std::string> positional_;
};

}  // namespace dfp::cli
