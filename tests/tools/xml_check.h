// A tiny well-formedness checker for the SVG the tools write: every tag
// closed in order, attribute values quoted, no raw '<' or stray '&' in text
// or attributes. Not a full XML parser: enough for what svg::Document emits.
#pragma once

#include <map>
#include <string>
#include <vector>

namespace dfp::test {

struct XmlCheck {
  bool ok = true;
  std::string error;
  std::map<std::string, int> count;  // elements by name
  std::string root;
};

inline bool entity_ok(const std::string& s, std::size_t amp) {
  for (const char* e : {"&amp;", "&lt;", "&gt;", "&quot;", "&apos;"})
    if (s.compare(amp, std::char_traits<char>::length(e), e) == 0) return true;
  return false;
}

inline XmlCheck check_xml(const std::string& s) {
  XmlCheck r;
  auto fail = [&](const std::string& why, std::size_t at) {
    r.ok = false;
    r.error = why + " at offset " + std::to_string(at);
    return r;
  };
  std::vector<std::string> open;
  std::size_t i = 0;
  if (s.rfind("<?xml", 0) == 0) i = s.find("?>") + 2;
  while (i < s.size()) {
    if (s[i] != '<') {
      if (s[i] == '&' && !entity_ok(s, i)) return fail("stray '&' in text", i);
      if (s[i] == '>') return fail("raw '>' in text", i);
      ++i;
      continue;
    }
    const bool closing = i + 1 < s.size() && s[i + 1] == '/';
    std::size_t j = i + (closing ? 2 : 1);
    std::size_t k = j;
    while (k < s.size() && (std::isalnum(static_cast<unsigned char>(s[k])) || s[k] == '-' || s[k] == ':')) ++k;
    const std::string name = s.substr(j, k - j);
    if (name.empty()) return fail("tag without a name", i);
    // Attributes: name="value" pairs up to '>' or '/>'.
    bool self_closing = false;
    while (true) {
      while (k < s.size() && std::isspace(static_cast<unsigned char>(s[k]))) ++k;
      if (k >= s.size()) return fail("unterminated tag <" + name, i);
      if (s[k] == '>') break;
      if (s[k] == '/' && k + 1 < s.size() && s[k + 1] == '>') {
        self_closing = true;
        ++k;
        break;
      }
      if (closing) return fail("attributes in a closing tag", k);
      const std::size_t eq = s.find('=', k);
      if (eq == std::string::npos || s[eq + 1] != '"') return fail("unquoted attribute in <" + name, k);
      const std::size_t end = s.find('"', eq + 2);
      if (end == std::string::npos) return fail("unterminated attribute in <" + name, k);
      for (std::size_t q = eq + 2; q < end; ++q) {
        if (s[q] == '<') return fail("raw '<' in an attribute", q);
        if (s[q] == '&' && !entity_ok(s, q)) return fail("stray '&' in an attribute", q);
      }
      k = end + 1;
    }
    if (closing) {
      if (open.empty() || open.back() != name) return fail("</" + name + "> does not close the open element", i);
      open.pop_back();
    } else {
      if (open.empty() && !r.root.empty()) return fail("second root element <" + name + ">", i);
      if (open.empty()) r.root = name;
      ++r.count[name];
      if (!self_closing) open.push_back(name);
    }
    i = k + 1;
  }
  if (!open.empty()) return fail("<" + open.back() + "> never closed", s.size());
  return r;
}

}  // namespace dfp::test
