// The one exception type of the project. Every message names the thing that
// is wrong (file, key, tensor, field), the expected and the actual value.
#pragma once

#include <stdexcept>
#include <string>

#include <dfp/export.h>

namespace dfp {

class DFP_EXPORT Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace dfp
