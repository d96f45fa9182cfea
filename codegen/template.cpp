#include "codegen/template.h"

#include <sstream>

#include <dfp/error.h>

namespace dfp::codegen {

namespace {

struct Line {
  std::string text;
  int number;
};

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t") - b + 1);
}

class Expander {
 public:
  Expander(const std::vector<Line>& lines, const Vars& vars, const std::string& name)
      : lines_(lines), vars_(vars), name_(name) {}

  std::string run() {
    std::string out;
    std::size_t i = 0;
    block(i, out, true, "");
    if (i != lines_.size()) fail(lines_[i].number, "unmatched '" + trim(lines_[i].text) + "'");
    return out;
  }

 private:
  [[noreturn]] void fail(int line, const std::string& what) const {
    throw Error(name_ + ":" + std::to_string(line) + ": " + what);
  }

  std::string value(const std::string& key, int line) const {
    const auto dot = key.find('.');
    if (dot != std::string::npos) {
      const std::string row = key.substr(0, dot), field = key.substr(dot + 1);
      for (auto it = rows_.rbegin(); it != rows_.rend(); ++it) {
        if (it->first != row) continue;
        const auto f = it->second->find(field);
        if (f == it->second->end()) fail(line, "row '" + row + "' has no field '" + field + "'");
        return f->second;
      }
      fail(line, "'" + row + "' is not the row of an enclosing $for");
    }
    const auto v = vars_.values.find(key);
    if (v == vars_.values.end()) fail(line, "unknown variable '" + key + "'");
    return v->second;
  }

  std::string substitute(const std::string& s, int line) const {
    std::string out;
    for (std::size_t i = 0; i < s.size(); ++i) {
      if (s[i] == '$' && i + 1 < s.size() && s[i + 1] == '{') {
        const auto end = s.find('}', i);
        if (end == std::string::npos) fail(line, "unterminated ${");
        out += value(s.substr(i + 2, end - i - 2), line);
        i = end;
      } else {
        out += s[i];
      }
    }
    return out;
  }

  // Lines from i up to the directive that ends this block (not consumed):
  // $endfor, $else, $endif or the end. `emit` false: parsed, not copied.
  void block(std::size_t& i, std::string& out, bool emit, const std::string& inside) {
    while (i < lines_.size()) {
      const Line& l = lines_[i];
      const std::string t = trim(l.text);
      if (t == "$endfor" || t == "$else" || t == "$endif") {
        if (inside.empty()) fail(l.number, "'" + t + "' outside any $for / $if");
        return;
      }
      if (t.rfind("$for ", 0) == 0) {
        std::istringstream ss(t.substr(5));
        std::string row, in, list;
        ss >> row >> in >> list;
        if (in != "in" || list.empty()) fail(l.number, "expected '$for ROW in LIST'");
        if (emit) list = substitute(list, l.number);
        const auto it = vars_.lists.find(list);
        if (emit && it == vars_.lists.end()) fail(l.number, "unknown list '" + list + "'");
        const std::size_t body = ++i;
        if (!emit || it->second.empty()) {
          block(i, out, false, "$for");
        } else {
          for (const Row& r : it->second) {
            i = body;
            rows_.push_back({row, &r});
            block(i, out, emit, "$for");
            rows_.pop_back();
          }
        }
        if (i == lines_.size() || trim(lines_[i].text) != "$endfor") fail(l.number, "$for without $endfor");
        ++i;
        continue;
      }
      if (t.rfind("$if ", 0) == 0) {
        const std::string v = emit ? value(trim(t.substr(4)), l.number) : "";
        const bool yes = !v.empty() && v != "0";
        ++i;
        block(i, out, emit && yes, "$if");
        if (i < lines_.size() && trim(lines_[i].text) == "$else") {
          ++i;
          block(i, out, emit && !yes, "$if");
        }
        if (i == lines_.size() || trim(lines_[i].text) != "$endif") fail(l.number, "$if without $endif");
        ++i;
        continue;
      }
      if (!t.empty() && t[0] == '$' && (t.size() < 2 || t[1] != '{')) fail(l.number, "unknown directive '" + t + "'");
      if (emit) out += substitute(l.text, l.number) + "\n";
      ++i;
    }
  }

  const std::vector<Line>& lines_;
  const Vars& vars_;
  const std::string& name_;
  std::vector<std::pair<std::string, const Row*>> rows_;
};

}  // namespace

std::string expand(const std::string& text, const Vars& vars, const std::string& name) {
  std::vector<Line> lines;
  std::istringstream ss(text);
  std::string l;
  int n = 0;
  while (std::getline(ss, l)) lines.push_back({l, ++n});
  return Expander(lines, vars, name).run();
}

}  // namespace dfp::codegen
