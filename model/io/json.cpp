#include "model/io/json.h"

#include <unordered_set>
#include <vector>

#include "model/io/detail.h"
#include <dfp/error.h>

namespace dfp::io {

namespace {

using nlohmann::json;

// nlohmann's json_sax_dom_parser (what json::parse uses without a callback:
// linear; a parser callback makes it quadratic in the number of values, 9 s
// for a 1 MB header of 20000 entries) with the two checks added.
class Checked {
 public:
  Checked(json& out, const std::string& name, const char* noun, int max_depth)
      : dom_(out, true), name_(name), noun_(noun), max_depth_(max_depth) {}

  bool null() { return dom_.null(); }
  bool boolean(bool v) { return dom_.boolean(v); }
  bool number_integer(json::number_integer_t v) { return dom_.number_integer(v); }
  bool number_unsigned(json::number_unsigned_t v) { return dom_.number_unsigned(v); }
  bool number_float(json::number_float_t v, const json::string_t& s) { return dom_.number_float(v, s); }
  bool string(json::string_t& v) { return dom_.string(v); }
  bool binary(json::binary_t& v) { return dom_.binary(v); }
  bool start_object(std::size_t n) {
    open(true);
    return dom_.start_object(n);
  }
  bool key(json::string_t& k) {
    Level& l = levels_.back();
    if (!l.keys.insert(k).second) {
      std::string where;
      for (std::size_t i = 0; i + 1 < levels_.size(); ++i)
        if (levels_[i].is_object) where += (where.empty() ? "" : ".") + levels_[i].current;
      throw Error(name_ + ": key " + detail::quote(k) + " appears twice" +
                  (where.empty() ? "" : " (in " + detail::quote(where) + ")"));
    }
    l.current = k;
    return dom_.key(k);
  }
  bool end_object() {
    levels_.pop_back();
    return dom_.end_object();
  }
  bool start_array(std::size_t n) {
    open(false);
    return dom_.start_array(n);
  }
  bool end_array() {
    levels_.pop_back();
    return dom_.end_array();
  }
  bool parse_error(std::size_t pos, const std::string& token, const nlohmann::detail::exception& e) {
    return dom_.parse_error(pos, token, e);
  }

 private:
  struct Level {
    bool is_object;
    std::unordered_set<std::string> keys;
    std::string current;
  };
  void open(bool is_object) {
    if (int(levels_.size()) >= max_depth_)
      throw Error(name_ + ": " + noun_ + " nests deeper than " + std::to_string(max_depth_) + " levels");
    levels_.push_back({is_object, {}, {}});
  }

  nlohmann::detail::json_sax_dom_parser<json> dom_;
  const std::string& name_;
  const char* noun_;
  int max_depth_;
  std::vector<Level> levels_;
};

}  // namespace

nlohmann::json parse_json(const char* begin, const char* end, const std::string& name, const char* noun,
                          int max_depth) {
  json out;
  Checked sax(out, name, noun, max_depth);
  json::sax_parse(begin, end, &sax);
  return out;
}

}  // namespace dfp::io
