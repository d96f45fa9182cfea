// The template expander of dfp-codegen, after XNNPACK's xngen: a template is
// compilable-looking C++ with
//   ${NAME}, ${ROW.FIELD}      the value of a variable, or of a field of the
//                              current row of a $for
//   $for ROW in LIST           the lines up to the matching $endfor, once per
//   $endfor                    row of LIST (a table of named fields)
//   $if NAME / $else / $endif  the lines if NAME (or ROW.FIELD) is neither
//                              empty nor "0"
// Directive lines may be indented; they are not copied. An unknown name is an
// error naming the template, the line and the name, so a template and its
// generator cannot drift apart silently.
#pragma once

#include <map>
#include <string>
#include <vector>

namespace dfp::codegen {

using Row = std::map<std::string, std::string>;

struct Vars {
  std::map<std::string, std::string> values;
  std::map<std::string, std::vector<Row>> lists;
};

// Expands `text` (the contents of the template file `name`).
std::string expand(const std::string& text, const Vars& vars, const std::string& name);

}  // namespace dfp::codegen
