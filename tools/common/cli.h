// A small command-line reader shared by the tools: "--name value" and
// "--flag" options, with errors that name the option.
#pragma once

#include <cstdlib>
#include <map>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace dfp::cli {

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
    }
  }
  bool has(const std::string& n) const { return values_.count(n) > 0; }
  std::string get(const std::string& n, const std::string& dflt = "") const {
    auto it = values_.find(n);
    return it == values_.end() ? dflt : it->second;
  }
  long integer(const std::string& n, long dflt) const {
    if (!has(n)) return dflt;
    const std::string v = get(n);
    char* end = nullptr;
    long x = std::strtol(v.c_str(), &end, 10);
    if (v.empty() || *end) throw std::invalid_argument("option --" + n + " expects an integer, got '" + v + "'");
    return x;
  }
  double number(const std::string& n, double dflt) const {
    if (!has(n)) return dflt;
    const std::string v = get(n);
    char* end = nullptr;
    double x = std::strtod(v.c_str(), &end);
    if (v.empty() || *end) throw std::invalid_argument("option --" + n + " expects a number, got '" + v + "'");
    return x;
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
  std::map<std::string, std::string> values_;
  std::vector<std::string> positional_;
};

}  // namespace dfp::cli
