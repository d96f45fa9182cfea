// JSON for the readers (safetensors headers, args.json): nlohmann's linear
// DOM builder, refusing what the format does not mean — a key given twice in
// one object (nlohmann keeps the last silently) and nesting deeper than a
// bound (destroying or printing a deep value recurses). Internal to model/.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace dfp::io {

// Parses [begin, end). dfp::Error "<name>: key 'k' appears twice" (with the
// enclosing keys when nested) or "<name>: <noun> nests deeper than <max_depth>
// levels"; malformed JSON throws nlohmann::json::exception.
nlohmann::json parse_json(const char* begin, const char* end, const std::string& name, const char* noun,
                          int max_depth);

}  // namespace dfp::io
