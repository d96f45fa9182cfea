// The library's messages (internal): to the application's LogHandler
// (dfp::set_log_handler, dfp_set_log_callback), or nowhere.
#pragma once

#include <string>

#include <dfp/planner.h>

namespace dfp {

void log_message(LogLevel level, const std::string& message);

}  // namespace dfp
