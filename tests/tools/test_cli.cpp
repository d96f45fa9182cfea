// The tools' strict number parsing (tools/common/cli.h): a value out of range,
// with trailing characters or that would wrap is an error naming the option
// and the range.
#include <doctest/doctest.h>

#include <stdexcept>
#include <string>
#include <vector>

#include "tools/common/cli.h"

using dfp::cli::parse_integer;
using dfp::cli::parse_number;

namespace {

std::string error_of(auto&& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no error)";
}

struct Argv {
  std::vector<std::string> s;
  std::vector<char*> p;
  explicit Argv(std::vector<std::string> a) : s(std::move(a)) {
    for (auto& x : s) p.push_back(x.data());
  }
  int argc() const { return int(p.size()); }
  char** argv() { return p.data(); }
};

}  // namespace

TEST_CASE("cli: integers in range parse exactly") {
  CHECK(parse_integer("3", "option --steps", 1, 1000) == 3);
  CHECK(parse_integer("-7", "x", -10, 10) == -7);
  CHECK(parse_integer("1000", "option --steps", 1, 1000) == 1000);
  CHECK(parse_integer("9223372036854775807", "option --seed", 0, dfp::cli::kMaxSeed) == dfp::cli::kMaxSeed);
}

TEST_CASE("cli: an integer that wraps, is out of range or has trailing characters names the option and the range") {
  // 4294967299 = 2^32 + 3: int(strtol(...)) planned with 3 steps before.
  CHECK(error_of([] { parse_integer("4294967299", "option --steps", 1, 1000); }) ==
        "option --steps expects an integer in 1 .. 1000, got '4294967299'");
  CHECK(error_of([] { parse_integer("99999999999999999999", "option --threads", 1, 64); }) ==
        "option --threads expects an integer in 1 .. 64, got '99999999999999999999'");
  CHECK(error_of([] { parse_integer("0", "option --threads", 1, 64); }) ==
        "option --threads expects an integer in 1 .. 64, got '0'");
  CHECK(error_of([] { parse_integer("-1", "option --seed", 0, 10); }) ==
        "option --seed expects an integer in 0 .. 10, got '-1'");
  for (const char* bad : {"", "3x", "3 ", " 3", "3.0", "0x10", "1e3", "+-3", "three"})
    CHECK(error_of([&] { parse_integer(bad, "option --steps", 1, 1000); }) ==
          std::string("option --steps expects an integer in 1 .. 1000, got '") + bad + "'");
}

TEST_CASE("cli: numbers: NaN, infinities, out of range and trailing characters are errors") {
  CHECK(parse_number("0.25", "option --w", -1, 1) == 0.25);
  CHECK(parse_number("-1e-3", "option --w", -1, 1) == -1e-3);
  CHECK(parse_number("1", "option --confidence", 0, 1) == 1);
  for (const char* bad : {"nan", "NaN", "inf", "-inf", "infinity", "2", "-1.5", "1e400", "0.5s", "", "0,5"})
    CHECK(error_of([&] { parse_number(bad, "option --w", -1, 1); }) ==
          std::string("option --w expects a number in -1 .. 1, got '") + bad + "'");
  CHECK(error_of([] { parse_number("3.5e38", "option --beta", -dfp::cli::kFloatMax, dfp::cli::kFloatMax); }) ==
        "option --beta expects a number in -3.40282347e+38 .. 3.40282347e+38, got '3.5e38'");
}

TEST_CASE("cli: Args::integer and Args::number apply the range to the option's value, or give the default") {
  Argv v({"tool", "--steps", "4294967299", "--w=0.5", "--threads", "2"});
  dfp::cli::Args a(v.argc(), v.argv(), {});
  CHECK(a.integer("threads", 1, 1, 64) == 2);
  CHECK(a.integer("repeat", 7, 0, 10) == 7);  // absent: the default, unchecked
  CHECK(a.number("w", 0, -1, 1) == 0.5);
  CHECK(error_of([&] { a.integer("steps", 10, 1, 1000); }) ==
        "option --steps expects an integer in 1 .. 1000, got '4294967299'");
  CHECK(error_of([&] { a.number("w", 0, 0, 0.25); }) == "option --w expects a number in 0 .. 0.25, got '0.5'");
}
