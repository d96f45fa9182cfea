#include <doctest/doctest.h>

#include <algorithm>

#include "tests/io/io_test_util.h"

using namespace dfp::io;
using namespace dfp::io::test;

namespace {

std::vector<std::uint8_t> st_file(const std::string& header, const std::vector<std::uint8_t>& data,
                                  std::uint64_t hlen_override = ~std::uint64_t{0}) {
  std::vector<std::uint8_t> out;
  const std::uint64_t n = hlen_override == ~std::uint64_t{0} ? header.size() : hlen_override;
  for (int k = 0; k < 8; ++k) out.push_back(static_cast<std::uint8_t>(n >> (8 * k)));
  out.insert(out.end(), header.begin(), header.end());
  out.insert(out.end(), data.begin(), data.end());
  return out;
}

std::string err(const std::vector<std::uint8_t>& f, const std::string& name = "x.safetensors") {
  return error_of([&] { read_safetensors(f.data(), f.size(), name); });
}

}  // namespace

TEST_CASE("safetensors: small file, dtypes, module. stripped, metadata ignored") {
  const std::vector<float> w = {1, 2, 3, 4, 5, 6};
  const std::vector<std::uint16_t> h = {0x3c00, 0x4000};
  std::vector<std::uint8_t> data = raw_bytes(w);
  const auto hb = raw_bytes(h);
  data.insert(data.end(), hb.begin(), hb.end());
  data.push_back(1);
  const auto f = st_file(
      R"({"__metadata__":{"format":"pt"},"module.w":{"dtype":"F32","shape":[2,3],"data_offsets":[0,24]},)"
      R"("h":{"dtype":"BF16","shape":[2],"data_offsets":[24,28]},"b":{"dtype":"BOOL","shape":[],"data_offsets":[28,29]},)"
      R"("e":{"dtype":"I64","shape":[0,4],"data_offsets":[29,29]}})",
      data);
  const TensorMap m = read_safetensors(f.data(), f.size(), "x.safetensors");
  REQUIRE(m.size() == 4);
  CHECK(values_of<float>(m.at("w")) == w);
  CHECK(m.at("w").shape == std::vector<std::int64_t>{2, 3});
  CHECK(m.at("h").dtype == DType::bf16);
  CHECK(values_of<std::uint16_t>(m.at("h")) == h);
  CHECK(m.at("b").dtype == DType::boolean);
  CHECK(m.at("b").shape.empty());
  CHECK(m.at("e").bytes.empty());
}

TEST_CASE("safetensors: header length past the end") {
  const std::vector<std::uint8_t> good = read_file(data_path("dfp_small/model.safetensors"));
  std::vector<std::uint8_t> bad(good.begin(), good.begin() + 100);
  const std::uint64_t n = 123456;
  for (int k = 0; k < 8; ++k) bad[static_cast<std::size_t>(k)] = static_cast<std::uint8_t>(n >> (8 * k));
  CHECK(err(bad) == "x.safetensors: header length 123456 exceeds file size 100");
  // the real header length of a file cut short
  std::vector<std::uint8_t> cut(good.begin(), good.begin() + 1000);
  CHECK(err(cut) == "x.safetensors: header length 23896 exceeds file size 1000");
  CHECK(err({1, 2, 3}) == "x.safetensors: file size 3 is smaller than the 8-byte header length");
}

TEST_CASE("safetensors: data_offsets past the end") {
  {
    const auto f = st_file(R"({"w":{"dtype":"F32","shape":[2],"data_offsets":[0,8]}})", {1, 2, 3, 4});
    CHECK(err(f) == "x.safetensors: tensor 'w': data_offsets [0, 8] exceed the data size 4 (file size 66, header length 54)");
  }
  {  // the golden file cut short: its last tensor reaches past the end
    const std::vector<std::uint8_t> good = read_file(data_path("dfp_small/model.safetensors"));
    const std::vector<std::uint8_t> cut(good.begin(), good.end() - 4);
    const std::string e = err(cut);
    CHECK(e.find("x.safetensors: tensor '") == 0);
    CHECK(e.find("] exceed the data size 7482940 (file size 7506844, header length 23896)") != std::string::npos);
  }
}

TEST_CASE("safetensors: data_offsets not matching the shape, out of order, overlapping") {
  CHECK(err(st_file(R"({"w":{"dtype":"F32","shape":[3],"data_offsets":[0,8]}})", std::vector<std::uint8_t>(8))) ==
        "x.safetensors: tensor 'w': data_offsets [0, 8] span 8 bytes, expected 12 (shape [3] x F32)");
  CHECK(err(st_file(R"({"w":{"dtype":"F32","shape":[1],"data_offsets":[8,4]}})", std::vector<std::uint8_t>(8))) ==
        "x.safetensors: tensor 'w': data_offsets [8, 4] out of order (begin > end)");
  CHECK(err(st_file(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]},"b":{"dtype":"F32","shape":[1],"data_offsets":[4,8]}})",
                    std::vector<std::uint8_t>(8))) ==
        "x.safetensors: tensors 'a' (data_offsets [0, 8]) and 'b' (data_offsets [4, 8]) overlap");
}

TEST_CASE("safetensors: unknown dtype, bad JSON, bad entries") {
  CHECK(err(st_file(R"({"w":{"dtype":"F8_E4M3","shape":[2],"data_offsets":[0,2]}})", {0, 0})) ==
        "x.safetensors: tensor 'w': unknown dtype 'F8_E4M3' (supported: F32, F64, F16, BF16, I64, I32, I16, I8, U8, BOOL)");
  {  // mutate the golden header: the first tensor's dtype
    std::vector<std::uint8_t> f = read_file(data_path("dfp_small/model.safetensors"));
    const std::string needle = "\"dtype\":\"F32\"";
    auto it = std::search(f.begin(), f.end(), needle.begin(), needle.end());
    REQUIRE(it != f.end());
    it[9] = 'Q';
    CHECK(err(f) == "x.safetensors: tensor 'decoder.decoder.dit.blocks.0.adaLN_modulation.1.bias': unknown dtype 'Q32' "
                    "(supported: F32, F64, F16, BF16, I64, I32, I16, I8, U8, BOOL)");
  }
  CHECK(err(st_file(R"({"w":{"dtype":"F32","shape":[2],)", {})) ==
        "x.safetensors: header is not valid JSON: [json.exception.parse_error.101] parse error at line 1, column 33: "
        "syntax error while parsing object key - unexpected end of input; expected string literal");
  CHECK(err(st_file("[1,2]", {})) == "x.safetensors: header is a JSON array, expected an object");
  CHECK(err(st_file(R"({"w":{"dtype":"F32","shape":[-2],"data_offsets":[0,0]}})", {})) ==
        "x.safetensors: tensor 'w': shape [-2] is not an array of non-negative integers");
  CHECK(err(st_file(R"({"w":{"dtype":"F32","shape":[2]}})", {})) == "x.safetensors: tensor 'w': header entry has no 'data_offsets'");
  CHECK(err(st_file(R"({"w":{"dtype":"F32","shape":[2],"data_offsets":[0]}})", {})) ==
        "x.safetensors: tensor 'w': data_offsets [0] is not [begin, end]");
}
