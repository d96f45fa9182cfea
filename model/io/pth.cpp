// Reader of torch.save zip archives (<root>/data.pkl + <root>/data/<key>).
//
// data.pkl is read by a restricted pickle machine that never calls anything:
// it only builds a tree of plain values. The opcodes accepted are those
// torch.save (pickle protocol 2) emits for a state dict or a training
// checkpoint, plus a few equally inert ones of later protocols (FRAME,
// MEMOIZE, SHORT_BINBYTES, BINBYTES):
//
//   PROTO FRAME STOP MARK EMPTY_DICT EMPTY_LIST EMPTY_TUPLE NONE NEWTRUE
//   NEWFALSE BININT BININT1 BININT2 LONG1 BINFLOAT BINUNICODE
//   SHORT_BINUNICODE SHORT_BINBYTES BINBYTES BINPUT LONG_BINPUT MEMOIZE
//   BINGET LONG_BINGET TUPLE TUPLE1 TUPLE2 TUPLE3 APPEND APPENDS SETITEM
//   SETITEMS GLOBAL REDUCE NEWOBJ BINPERSID BUILD
//
// GLOBAL may only name collections.OrderedDict, torch._utils._rebuild_tensor_v2
// or a torch.<X>Storage type. REDUCE/NEWOBJ "call" only OrderedDict (with no
// arguments: an empty dict) and _rebuild_tensor_v2 (which records a tensor
// view); BINPERSID only resolves ('storage', torch.<X>Storage, key, location,
// numel) to a storage reference; BUILD is accepted only to attach
// {'_metadata': ...} to an OrderedDict, and ignored.
#include <cstring>
#include <memory>
#include <new>
#include <unordered_map>

#include "model/io/detail.h"
#include "model/io/readers.h"
#include "model/io/zip_archive.h"

namespace dfp::io {

namespace {

constexpr int kMaxDepth = 256;               // nesting of containers
// Values created by one pickle. A training checkpoint with its optimizer
// state makes tens of thousands; each value costs ~100 bytes, and a deflated
// data.pkl of 18 KB can ask for millions (8M took 1.2 GB and 11 s under ASan).
constexpr std::size_t kMaxObjects = 1u << 20;
// Memory the values may take, bounded by the pickle's own size: a real
// state dict's values take about 13 bytes per pickle byte (the golden
// checkpoints: 14.1 for dfp_small/model.pth, 12.2 for dp_small's training
// checkpoint). Without it, a few opcodes repeated (BINGET of one long key +
// SETITEM into fresh dicts, APPEND of one value) grow containers and key
// copies without creating values.
// Strings are shared, never copied (a memoised 1 MiB key given to 4096
// BINPERSIDs took 4 GiB as copies): what the values take is what the input
// materialises, plus the containers' growth.
constexpr std::size_t kMemoryPerByte = 128;
constexpr std::size_t kMemoryFloor = std::size_t(1) << 20;
constexpr std::size_t kMaxMemory = std::size_t(512) << 20;
// Work: the bytes opcodes touch beyond a fixed amount each (hashing a dict
// key, copying an argument tuple), bounded by the pickle's size like its
// memory (the opcodes themselves are at most its bytes). Without it, SETITEM
// of one memoised 1 MiB key 100,000 times hashed 100 GB (> 30 s) while
// allocating nothing. The golden checkpoints touch 0.6 bytes per pickle
// byte; the most any input may touch is 4 GiB, about a second of memory
// traffic.
constexpr std::uint64_t kWorkPerByte = 64;
constexpr std::uint64_t kWorkFloor = std::uint64_t(16) << 20;
constexpr std::uint64_t kMaxWork = std::uint64_t(4) << 30;

enum class Kind : std::uint8_t { none, boolean, integer, real, str, bytes, list, tuple, dict, global, storage, tensor };

const char* kind_name(Kind k) {
  switch (k) {
    case Kind::none: return "None";
    case Kind::boolean: return "bool";
    case Kind::integer: return "int";
    case Kind::real: return "float";
    case Kind::str: return "str";
    case Kind::bytes: return "bytes";
    case Kind::list: return "list";
    case Kind::tuple: return "tuple";
    case Kind::dict: return "dict";
    case Kind::global: return "global";
    case Kind::storage: return "storage";
    case Kind::tensor: return "tensor";
  }
  return "?";
}

std::string a_kind(Kind k) {
  const char* n = kind_name(k);
  return std::string(n[0] == 'i' ? "an " : "a ") + n;
}

enum class Global : std::uint8_t { ordered_dict, rebuild_tensor_v2, storage_type };

// A string of the pickle, shared by every value that holds it (a storage
// refers to its persistent id's key): never copied.
using Str = std::shared_ptr<const std::string>;

// One value of the tree. Containers refer to their elements by index into
// the machine's arena, so no recursion is ever needed to build, share or
// destroy values, and cycles (possible through the memo) are harmless.
struct Value {
  Kind kind = Kind::none;
  std::uint8_t tag = 0;     // global: Global; storage/storage_type: DType
  int depth = 1;            // container nesting
  std::int64_t i = 0;       // integer / bool; storage: numel; tensor: offset
  double f = 0;             // real
  Str s;                    // str / bytes / global name / storage key
  std::vector<int> items;   // list/tuple elements; dict: k0, v0, k1, v1, ...; tensor: [storage]
  std::vector<std::int64_t> dims;  // tensor: size..., stride...

  const std::string& str() const {
    static const std::string empty;
    return s ? *s : empty;
  }
};

struct StorageType {
  const char* name;
  DType dtype;
};

constexpr StorageType kStorageTypes[] = {
    {"FloatStorage", DType::f32}, {"DoubleStorage", DType::f64}, {"HalfStorage", DType::f16},
    {"BFloat16Storage", DType::bf16}, {"LongStorage", DType::i64}, {"IntStorage", DType::i32},
    {"ShortStorage", DType::i16}, {"CharStorage", DType::i8}, {"ByteStorage", DType::u8},
    {"BoolStorage", DType::boolean},
};

std::string hex2(unsigned v) {
  static const char* hex = "0123456789abcdef";
  std::string s = "0x";
  s += hex[(v >> 4) & 15];
  s += hex[v & 15];
  return s;
}

class Machine {
 public:
  Machine(const std::uint8_t* p, std::size_t n, std::string where)
      : p_(p), n_(n), where_(std::move(where)),
        max_memory_(std::min(kMaxMemory, kMemoryFloor + kMemoryPerByte * n)),
        max_work_(std::min(kMaxWork, kWorkFloor + kWorkPerByte * std::uint64_t(n))) {
    // Shared constants: None, False, True.
    add(Kind::none);
    add(Kind::boolean).i = 0;
    add(Kind::boolean).i = 1;
  }

  int run();
  const Value& at(int i) const { return vals_[static_cast<std::size_t>(i)]; }
  const std::string& where() const { return where_; }

  // Dict lookup by string key; -1 if absent.
  int dict_get(int dict, const std::string& key) const {
    const Value& d = at(dict);
    for (std::size_t k = 0; k + 1 < d.items.size(); k += 2) {
      const Value& kv = at(d.items[k]);
      if (kv.kind == Kind::str && kv.str() == key) return d.items[k + 1];
    }
    return -1;
  }

 private:
  [[noreturn]] void fail(const std::string& msg, const std::string& tail = "") const {
    throw Error(where_ + ": " + msg + " at byte " + std::to_string(op_pos_) + tail);
  }

  // Every allocation that grows with the input is counted here, before it
  // is made: `bytes` for `what`.
  void spend(std::size_t bytes, const char* what) {
    if (bytes > max_memory_ - memory_)
      fail("the pickle's values need more than " + std::to_string(max_memory_) + " bytes (1 MiB + " +
           std::to_string(kMemoryPerByte) + " per byte of its " + std::to_string(n_) + ", at most " +
           std::to_string(kMaxMemory) + "): " + what + " of " + std::to_string(bytes) + " bytes with " +
           std::to_string(memory_) + " spent");
    memory_ += bytes;
  }
  // Every opcode's work beyond a fixed amount is counted here, before it is
  // done: `bytes` touched by `op` for `what`.
  void work(std::uint64_t bytes, const char* op, const char* what) {
    if (bytes > max_work_ - work_)
      fail(std::string(op) + ": " + what + " of " + std::to_string(bytes) +
           " bytes would exceed the pickle's work budget of " + std::to_string(max_work_) +
           " bytes touched (16 MiB + " + std::to_string(kWorkPerByte) + " per byte of its " + std::to_string(n_) +
           ", at most " + std::to_string(kMaxWork) + "; " + std::to_string(work_) + " touched by then)");
    work_ += bytes;
  }
  Value& add(Kind k) {
    if (vals_.size() >= kMaxObjects)
      throw Error(where_ + ": more than " + std::to_string(kMaxObjects) + " objects at byte " +
                  std::to_string(op_pos_));
    spend(sizeof(Value), "a value");
    vals_.emplace_back();
    vals_.back().kind = k;
    return vals_.back();
  }
  int last() const { return static_cast<int>(vals_.size()) - 1; }
  int new_value(Kind k) {
    add(k);
    return last();
  }
  Value& val(int i) { return vals_[static_cast<std::size_t>(i)]; }

  // --- input ---
  const std::uint8_t* take(std::size_t n, const char* op) {
    if (n_ - pos_ < n)
      fail(std::string("truncated ") + op + " (needs " + std::to_string(n) + " bytes, " +
           std::to_string(n_ - pos_) + " left)");
    const std::uint8_t* q = p_ + pos_;
    pos_ += n;
    return q;
  }
  std::uint64_t le(std::size_t n, const char* op) {
    const std::uint8_t* q = take(n, op);
    std::uint64_t v = 0;
    for (std::size_t k = 0; k < n; ++k) v |= static_cast<std::uint64_t>(q[k]) << (8 * k);
    return v;
  }
  std::string line(const char* op) {
    const std::size_t start = pos_;
    while (pos_ < n_ && p_[pos_] != '\n') {
      if (pos_ - start > 256) fail(std::string(op) + " name longer than 256 bytes");
      ++pos_;
    }
    if (pos_ >= n_) fail(std::string("truncated ") + op + " (no newline)");
    std::string s(reinterpret_cast<const char*>(p_ + start), pos_ - start);
    ++pos_;
    return s;
  }

  // --- stack ---
  // The stack, the marks and the memo take no new value per opcode, so they
  // get the same budget as the values (a deflated pickle repeats opcodes).
  void push(int v) {
    if (stack_.size() >= kMaxObjects) fail("stack deeper than " + std::to_string(kMaxObjects));
    stack_.push_back(v);
  }
  void mark() {
    if (marks_.size() >= kMaxObjects) fail("more than " + std::to_string(kMaxObjects) + " MARKs");
    marks_.push_back(stack_.size());
  }
  std::size_t fence() const { return marks_.empty() ? 0 : marks_.back(); }
  int pop(const char* op) {
    if (stack_.size() <= fence()) fail(std::string("stack underflow in ") + op);
    const int v = stack_.back();
    stack_.pop_back();
    return v;
  }
  int top(const char* op) {
    if (stack_.size() <= fence()) fail(std::string("stack underflow in ") + op);
    return stack_.back();
  }
  // Pops everything above the topmost MARK, and the mark.
  std::vector<int> pop_mark(const char* op) {
    if (marks_.empty()) fail(std::string("no MARK for ") + op);
    const std::size_t m = marks_.back();
    marks_.pop_back();
    std::vector<int> items(stack_.begin() + static_cast<std::ptrdiff_t>(m), stack_.end());
    stack_.resize(m);
    return items;
  }

  void check_depth(int d) {
    if (d > kMaxDepth) fail("nesting deeper than " + std::to_string(kMaxDepth));
  }
  int make_tuple(std::vector<int> items) {
    int d = 1;
    for (int it : items) d = std::max(d, at(it).depth + 1);
    check_depth(d);
    spend(items.size() * sizeof(int), "a tuple's items");
    const int t = new_value(Kind::tuple);
    val(t).items = std::move(items);
    val(t).depth = d;
    return t;
  }
  void grow_depth(int container, int child) {
    const int d = at(child).depth + 1;
    check_depth(d);
    if (d > at(container).depth) val(container).depth = d;
  }

  // Hashable key of a dict key value. A str or bytes key is copied and
  // hashed on every SETITEM: its bytes are work.
  std::string key_of(int k, const char* op) {
    const Value& v = at(k);
    switch (v.kind) {
      case Kind::str:
      case Kind::bytes:
        work(v.str().size(), op, "hashing a dict key");
        return std::string(1, v.kind == Kind::str ? 's' : 'b').append(v.str());
      case Kind::integer:
      case Kind::boolean: return std::string(1, 'i').append(std::to_string(v.i));
      case Kind::none: return std::string(1, 'n');
      default: fail(std::string(op) + ": unsupported dict key of type " + kind_name(v.kind));
    }
  }
  void set_item(int dict, int k, int v, const char* op) {
    if (at(dict).kind != Kind::dict)
      fail(std::string(op) + " on " + a_kind(at(dict).kind) + ", expected a dict");
    std::string hk = key_of(k, op);
    grow_depth(dict, v);
    auto& index = dict_index_[dict];
    auto it = index.find(hk);
    if (it != index.end()) {
      val(dict).items[it->second + 1] = v;
    } else {
      spend(hk.size() + 64 + 2 * sizeof(int), "a dict entry");  // the index node and the two items
      index.emplace(std::move(hk), at(dict).items.size());
      val(dict).items.push_back(k);
      val(dict).items.push_back(v);
    }
  }
  void append(int list, int v, const char* op) {
    if (at(list).kind != Kind::list)
      fail(std::string(op) + " on " + a_kind(at(list).kind) + ", expected a list");
    grow_depth(list, v);
    spend(sizeof(int), "a list item");
    val(list).items.push_back(v);
  }

  void memo_put(std::uint64_t idx) {
    if (stack_.empty()) fail("stack underflow in memo put");
    if (!memo_.count(idx)) {
      if (memo_.size() >= kMaxObjects) fail("more than " + std::to_string(kMaxObjects) + " memo entries");
      spend(48, "a memo entry");  // a hash node
    }
    memo_[idx] = stack_.back();
  }
  void memo_get(std::uint64_t idx) {
    auto it = memo_.find(idx);
    if (it == memo_.end()) fail("memo index " + std::to_string(idx) + " not defined");
    push(it->second);
  }

  int do_global(const std::string& module, const std::string& name);
  int do_reduce(int callable, int args, const char* op);
  int do_persid(int pid);
  void do_build(int obj, int state);

  std::int64_t int_arg(int v, const char* what) {
    const Value& x = at(v);
    if (x.kind != Kind::integer) fail(std::string("_rebuild_tensor_v2: ") + what + " is " + a_kind(x.kind) + ", expected an int");
    return x.i;
  }
  std::vector<std::int64_t> int_tuple_arg(int v, const char* what) {
    const Value& x = at(v);
    if (x.kind != Kind::tuple && x.kind != Kind::list)
      fail(std::string("_rebuild_tensor_v2: ") + what + " is " + a_kind(x.kind) + ", expected a tuple of ints");
    // The tensor keeps the ints (a memoised tuple of 250k ints given to
    // every tensor is 2 MB per tensor): paid for before they are copied.
    spend(x.items.size() * sizeof(std::int64_t), std::strcmp(what, "size") == 0 ? "a tensor's size" : "a tensor's stride");
    std::vector<std::int64_t> out;
    for (int e : x.items) out.push_back(int_arg(e, what));
    return out;
  }

  const std::uint8_t* p_;
  std::size_t n_;
  std::string where_;
  std::size_t pos_ = 0;
  std::size_t op_pos_ = 0;
  std::size_t max_memory_, memory_ = 0;
  std::uint64_t max_work_, work_ = 0;
  std::vector<Value> vals_;
  std::vector<int> stack_;
  std::vector<std::size_t> marks_;
  std::unordered_map<std::uint64_t, int> memo_;
  std::unordered_map<int, std::unordered_map<std::string, std::size_t>> dict_index_;
};

int Machine::do_global(const std::string& module, const std::string& name) {
  const std::string full = module + "." + name;
  spend(full.size(), "a global's name");
  const int g = new_value(Kind::global);
  val(g).s = std::make_shared<const std::string>(full);
  if (module == "collections" && name == "OrderedDict") {
    val(g).tag = static_cast<std::uint8_t>(Global::ordered_dict);
    return g;
  }
  if (module == "torch._utils" && name == "_rebuild_tensor_v2") {
    val(g).tag = static_cast<std::uint8_t>(Global::rebuild_tensor_v2);
    return g;
  }
  if (module == "torch" && name.size() > 7 && name.compare(name.size() - 7, 7, "Storage") == 0) {
    for (const StorageType& st : kStorageTypes) {
      if (name == st.name) {
        val(g).tag = static_cast<std::uint8_t>(Global::storage_type);
        val(g).i = static_cast<std::int64_t>(st.dtype);
        return g;
      }
    }
    fail("unsupported storage type " + detail::quote(full),
         " (RawTensor holds float, double, half, bfloat16, long, int, short, char, byte and bool storages)");
  }
  fail("forbidden global " + detail::quote(full),
       " (only collections.OrderedDict, torch._utils._rebuild_tensor_v2 and torch.*Storage are allowed)");
}

int Machine::do_reduce(int callable, int args, const char* op) {
  const Value& c = at(callable);
  if (c.kind != Kind::global) fail(std::string(op) + ": cannot call " + a_kind(c.kind));
  if (at(args).kind != Kind::tuple) fail(std::string(op) + ": arguments are " + a_kind(at(args).kind) + ", expected a tuple");
  work(at(args).items.size() * sizeof(int), op, "copying an argument tuple");
  const std::vector<int> a = at(args).items;
  switch (static_cast<Global>(c.tag)) {
    case Global::ordered_dict: {
      if (!a.empty()) fail(std::string(op) + ": collections.OrderedDict called with " + std::to_string(a.size()) + " arguments, expected none");
      return new_value(Kind::dict);
    }
    case Global::rebuild_tensor_v2: {
      if (std::strcmp(op, "REDUCE") != 0) break;
      // (storage, storage_offset, size, stride, requires_grad, backward_hooks[, metadata])
      if (a.size() != 6 && a.size() != 7)
        fail("_rebuild_tensor_v2 called with " + std::to_string(a.size()) + " arguments, expected 6 or 7");
      if (at(a[0]).kind != Kind::storage)
        fail(std::string("_rebuild_tensor_v2: storage argument is ") + a_kind(at(a[0]).kind));
      const std::int64_t offset = int_arg(a[1], "storage_offset");
      std::vector<std::int64_t> size = int_tuple_arg(a[2], "size");
      std::vector<std::int64_t> stride = int_tuple_arg(a[3], "stride");
      if (size.size() != stride.size())
        fail("_rebuild_tensor_v2: size " + shape_str(size) + " and stride " + shape_str(stride) + " differ in rank");
      if (at(a[4]).kind != Kind::boolean)
        fail(std::string("_rebuild_tensor_v2: requires_grad is ") + a_kind(at(a[4]).kind));
      if (at(a[5]).kind != Kind::dict)
        fail(std::string("_rebuild_tensor_v2: backward_hooks is ") + a_kind(at(a[5]).kind) + ", expected an OrderedDict");
      if (a.size() == 7 && at(a[6]).kind != Kind::dict && at(a[6]).kind != Kind::none)
        fail(std::string("_rebuild_tensor_v2: metadata is ") + a_kind(at(a[6]).kind));
      const int t = new_value(Kind::tensor);
      Value& tv = val(t);
      tv.i = offset;
      tv.items = {a[0]};
      tv.dims = std::move(size);
      tv.dims.insert(tv.dims.end(), stride.begin(), stride.end());
      return t;
    }
    case Global::storage_type: break;
  }
  fail(std::string(op) + ": cannot call " + detail::quote(c.str()));
}

int Machine::do_persid(int pid) {
  const Value& t = at(pid);
  if (t.kind != Kind::tuple || t.items.size() != 5)
    fail("persistent id is not a ('storage', type, key, location, numel) tuple");
  const Value& tag = at(t.items[0]);
  const Value& type = at(t.items[1]);
  const Value& key = at(t.items[2]);
  const Value& loc = at(t.items[3]);
  const Value& numel = at(t.items[4]);
  if (tag.kind != Kind::str || tag.str() != "storage") fail("persistent id tag is not 'storage'");
  if (type.kind != Kind::global || type.tag != static_cast<std::uint8_t>(Global::storage_type))
    fail("persistent id storage type is not a torch.*Storage");
  if (key.kind != Kind::str) fail(std::string("persistent id key is ") + a_kind(key.kind) + ", expected a str");
  if (loc.kind != Kind::str) fail(std::string("persistent id location is ") + a_kind(loc.kind) + ", expected a str");
  if (numel.kind != Kind::integer || numel.i < 0) fail("persistent id numel is not a non-negative int");
  const auto dtype = static_cast<std::uint8_t>(type.i);
  // The key is shared, not copied: a memoised 1 MiB key given to 4096
  // persistent ids took 4 GiB as copies.
  const Str k = key.s;
  const std::int64_t n = numel.i;
  const int s = new_value(Kind::storage);
  val(s).tag = dtype;
  val(s).s = k;
  val(s).i = n;
  return s;
}

void Machine::do_build(int obj, int state) {
  const Value& o = at(obj);
  const Value& st = at(state);
  if (o.kind == Kind::dict && st.kind == Kind::dict) {
    bool only_metadata = true;
    for (std::size_t k = 0; k < st.items.size(); k += 2) {
      const Value& kv = at(st.items[k]);
      if (kv.kind != Kind::str || kv.str() != "_metadata") {
        only_metadata = false;  // and no more work on a memoised state of many items
        break;
      }
    }
    if (only_metadata) return;  // OrderedDict._metadata of a state dict: ignored
  }
  fail(std::string("BUILD of ") + a_kind(st.kind) + " on " + a_kind(o.kind) +
       " (only {'_metadata': ...} on an OrderedDict is accepted)");
}

int Machine::run() {
  while (pos_ < n_) {
    op_pos_ = pos_;
    const std::uint8_t op = p_[pos_++];
    switch (op) {
      case 0x80: {  // PROTO
        const unsigned v = static_cast<unsigned>(le(1, "PROTO"));
        if (v > 5) fail("unsupported pickle protocol " + std::to_string(v));
        break;
      }
      case 0x95: le(8, "FRAME"); break;  // FRAME: length of the next frame, no semantics
      case '.': {  // STOP
        if (stack_.empty()) fail("stack underflow in STOP");
        return stack_.back();
      }
      case '(': mark(); break;                            // MARK
      case '}': push(new_value(Kind::dict)); break;      // EMPTY_DICT
      case ']': push(new_value(Kind::list)); break;      // EMPTY_LIST
      case ')': push(make_tuple({})); break;             // EMPTY_TUPLE
      case 'N': push(0); break;                          // NONE
      case 0x89: push(1); break;                         // NEWFALSE
      case 0x88: push(2); break;                         // NEWTRUE
      case 'J': {  // BININT
        const auto v = static_cast<std::int32_t>(static_cast<std::uint32_t>(le(4, "BININT")));
        const int x = new_value(Kind::integer);
        val(x).i = v;
        push(x);
        break;
      }
      case 'K': {  // BININT1
        const int x = new_value(Kind::integer);
        val(x).i = static_cast<std::int64_t>(le(1, "BININT1"));
        push(x);
        break;
      }
      case 'M': {  // BININT2
        const int x = new_value(Kind::integer);
        val(x).i = static_cast<std::int64_t>(le(2, "BININT2"));
        push(x);
        break;
      }
      case 0x8a: {  // LONG1: n-byte two's complement little-endian
        const std::size_t len = static_cast<std::size_t>(le(1, "LONG1"));
        if (len > 8) fail("LONG1 of " + std::to_string(len) + " bytes does not fit 64 bits");
        std::uint64_t u = len ? le(len, "LONG1") : 0;
        if (len && len < 8 && (u >> (8 * len - 1)) & 1) u |= ~std::uint64_t{0} << (8 * len);
        const int x = new_value(Kind::integer);
        val(x).i = static_cast<std::int64_t>(u);
        push(x);
        break;
      }
      case 'G': {  // BINFLOAT: big-endian double
        const std::uint8_t* q = take(8, "BINFLOAT");
        std::uint64_t u = 0;
        for (int k = 0; k < 8; ++k) u = (u << 8) | q[k];
        double d;
        std::memcpy(&d, &u, sizeof d);
        const int x = new_value(Kind::real);
        val(x).f = d;
        push(x);
        break;
      }
      case 'X':     // BINUNICODE
      case 0x8c:    // SHORT_BINUNICODE
      case 'B':     // BINBYTES
      case 'C': {   // SHORT_BINBYTES
        const bool shrt = op == 0x8c || op == 'C';
        const char* nm = op == 'X' ? "BINUNICODE" : op == 0x8c ? "SHORT_BINUNICODE" : op == 'B' ? "BINBYTES" : "SHORT_BINBYTES";
        const std::size_t len = static_cast<std::size_t>(le(shrt ? 1 : 4, nm));
        const std::uint8_t* q = take(len, nm);
        spend(len, "a string");
        const int x = new_value(op == 'X' || op == 0x8c ? Kind::str : Kind::bytes);
        val(x).s = std::make_shared<const std::string>(reinterpret_cast<const char*>(q), len);
        push(x);
        break;
      }
      case 'q': memo_put(le(1, "BINPUT")); break;
      case 'r': memo_put(le(4, "LONG_BINPUT")); break;
      case 0x94: memo_put(memo_.size()); break;  // MEMOIZE
      case 'h': memo_get(le(1, "BINGET")); break;
      case 'j': memo_get(le(4, "LONG_BINGET")); break;
      case 't': push(make_tuple(pop_mark("TUPLE"))); break;
      case 0x85: {  // TUPLE1
        const int a = pop("TUPLE1");
        push(make_tuple({a}));
        break;
      }
      case 0x86: {  // TUPLE2
        const int b = pop("TUPLE2");
        const int a = pop("TUPLE2");
        push(make_tuple({a, b}));
        break;
      }
      case 0x87: {  // TUPLE3
        const int c = pop("TUPLE3");
        const int b = pop("TUPLE3");
        const int a = pop("TUPLE3");
        push(make_tuple({a, b, c}));
        break;
      }
      case 'a': {  // APPEND
        const int v = pop("APPEND");
        append(top("APPEND"), v, "APPEND");
        break;
      }
      case 'e': {  // APPENDS
        const std::vector<int> items = pop_mark("APPENDS");
        const int list = top("APPENDS");
        for (int v : items) append(list, v, "APPENDS");
        break;
      }
      case 's': {  // SETITEM
        const int v = pop("SETITEM");
        const int k = pop("SETITEM");
        set_item(top("SETITEM"), k, v, "SETITEM");
        break;
      }
      case 'u': {  // SETITEMS
        const std::vector<int> items = pop_mark("SETITEMS");
        if (items.size() % 2) fail("SETITEMS with an odd number of items");
        const int dict = top("SETITEMS");
        for (std::size_t k = 0; k < items.size(); k += 2) set_item(dict, items[k], items[k + 1], "SETITEMS");
        break;
      }
      case 'c': {  // GLOBAL
        const std::string module = line("GLOBAL");
        const std::string name = line("GLOBAL");
        push(do_global(module, name));
        break;
      }
      case 'R': {  // REDUCE
        const int args = pop("REDUCE");
        const int callable = pop("REDUCE");
        push(do_reduce(callable, args, "REDUCE"));
        break;
      }
      case 0x81: {  // NEWOBJ (cls.__new__(cls, *args)): OrderedDict only
        const int args = pop("NEWOBJ");
        const int cls = pop("NEWOBJ");
        if (at(cls).kind != Kind::global || at(cls).tag != static_cast<std::uint8_t>(Global::ordered_dict))
          fail("NEWOBJ: only collections.OrderedDict can be instantiated");
        push(do_reduce(cls, args, "NEWOBJ"));
        break;
      }
      case 'Q': {  // BINPERSID
        const int pid = pop("BINPERSID");
        push(do_persid(pid));
        break;
      }
      case 'b': {  // BUILD
        const int state = pop("BUILD");
        do_build(top("BUILD"), state);
        break;
      }
      default: {
        std::string s = "unsupported pickle opcode " + hex2(op);
        if (op >= 0x20 && op < 0x7f) s += std::string(" ('") + static_cast<char>(op) + "')";
        fail(s);
      }
    }
  }
  op_pos_ = pos_;
  fail("pickle ended without STOP");
}

struct Archive {
  std::string root;  // "<root>/"
  long pkl = -1;
};

Archive locate(const ZipReader& zip, const std::string& name) {
  Archive a;
  for (std::size_t i = 0; i < zip.size(); ++i) {
    const std::string& e = zip.entry_name(i);
    static const std::string suffix = "data.pkl";
    if (e.size() < suffix.size() || e.compare(e.size() - suffix.size(), suffix.size(), suffix) != 0) continue;
    const std::string root = e.substr(0, e.size() - suffix.size());
    if (!root.empty() && (root.back() != '/' || root.find('/') != root.size() - 1)) continue;
    if (a.pkl >= 0)
      throw Error(name + ": more than one data.pkl ('" + zip.entry_name(static_cast<std::size_t>(a.pkl)) +
                  "' and '" + e + "')");
    a.pkl = static_cast<long>(i);
    a.root = root;
  }
  if (a.pkl < 0) throw Error(name + ": no data.pkl in the archive (not a torch.save file)");
  return a;
}

// The reader proper; read_pth turns a std::bad_alloc in it into a dfp::Error.
TensorMap read_pth_in(const std::uint8_t* data, std::size_t size, const std::string& name, detail::Budget& budget);

}  // namespace

TensorMap read_pth(const std::uint8_t* data, std::size_t size, const std::string& name, const ReadLimits& limits) {
  if (size >= 2 && data[0] == 0x80 && data[1] <= 5)
    throw Error(name + ": legacy (non-zip) torch.save format is not supported; re-save with torch >= 1.6");
  detail::Budget budget(limits.max_bytes);
  try {
    return read_pth_in(data, size, name, budget);
  } catch (const std::bad_alloc&) {
    budget.out_of_memory(name);
  }
}

namespace {

TensorMap read_pth_in(const std::uint8_t* data, std::size_t size, const std::string& name, detail::Budget& budget) {
  ZipReader zip(data, size, name);
  const Archive ar = locate(zip, name);

  const long bo = zip.find(ar.root + "byteorder");
  if (bo >= 0) {
    const std::vector<std::uint8_t> b = zip.read(static_cast<std::size_t>(bo), &budget);
    std::string order(b.begin(), b.end());
    while (!order.empty() && (order.back() == '\n' || order.back() == ' ')) order.pop_back();
    if (order != "little")
      throw Error(name + ": byteorder is " + detail::quote(order) + ", only 'little' is supported");
  }

  const std::vector<std::uint8_t> pkl = zip.read(static_cast<std::size_t>(ar.pkl), &budget);
  Machine m(pkl.data(), pkl.size(), name + ": data.pkl");
  const int top = m.run();
  if (m.at(top).kind != Kind::dict)
    throw Error(name + ": data.pkl: top-level object is " + a_kind(m.at(top).kind) + ", expected a dict");

  int sd = top;
  std::string which = "top-level dict";
  for (const char* k : {"ema_state_dict", "model"}) {
    const int v = m.dict_get(top, k);
    if (v >= 0 && m.at(v).kind == Kind::dict) {
      sd = v;
      which = std::string("'") + k + "'";
      break;
    }
    if (v >= 0 && m.at(v).kind != Kind::none)
      throw Error(name + ": data.pkl: '" + k + "' is " + a_kind(m.at(v).kind) + ", expected a dict");
  }

  std::unordered_map<std::string, std::vector<std::uint8_t>> storages;
  std::unordered_map<const std::string*, const std::vector<std::uint8_t>*> by_string;
  TensorMap out;
  const Value& d = m.at(sd);
  for (std::size_t k = 0; k + 1 < d.items.size(); k += 2) {
    const Value& kv = m.at(d.items[k]);
    const Value& tv = m.at(d.items[k + 1]);
    if (kv.kind != Kind::str || tv.kind != Kind::tensor) continue;
    const std::string& key = kv.str();
    const Value& sv = m.at(tv.items[0]);
    const auto dtype = static_cast<DType>(sv.tag);
    const std::size_t es = dtype_size(dtype);
    const std::size_t rank = tv.dims.size() / 2;
    const std::vector<std::int64_t> shape(tv.dims.begin(), tv.dims.begin() + static_cast<std::ptrdiff_t>(rank));
    const std::vector<std::int64_t> stride(tv.dims.begin() + static_cast<std::ptrdiff_t>(rank), tv.dims.end());
    const std::string tname = name + ": tensor " + detail::quote(key);

    std::int64_t numel = 0, extent = 0, storage_bytes = 0;
    if (!detail::checked_numel(shape, &numel) || !detail::view_extent(shape, stride, &extent) ||
        tv.i < 0 || !detail::mul_ok(sv.i, static_cast<std::int64_t>(es), &storage_bytes))
      throw Error(tname + ": invalid view (offset " + std::to_string(tv.i) + ", size " + shape_str(shape) +
                  ", stride " + shape_str(stride) + ")");

    const std::string& skey = sv.str();
    auto entry = [&] { return ar.root + "data/" + skey; };
    // By the key's shared string first: a storage shared by many tensors
    // (one memoised persistent id) costs no hashing of its key per tensor.
    const std::vector<std::uint8_t>* st = nullptr;
    if (auto seen = by_string.find(&skey); seen != by_string.end()) {
      st = seen->second;
    } else {
      auto it = storages.find(skey);
      if (it == storages.end()) {
        const long idx = zip.find(entry());
        if (idx < 0) throw Error(tname + ": storage entry '" + entry() + "' is not in the archive");
        // torch.save writes numel x dtype bytes: never inflate more.
        const std::uint64_t recorded = zip.entry_size(static_cast<std::size_t>(idx));
        if (recorded != static_cast<std::uint64_t>(storage_bytes))
          throw Error(tname + ": storage '" + entry() + "' holds " + std::to_string(recorded) + " bytes, expected " +
                      std::to_string(storage_bytes) + " (" + std::to_string(sv.i) + " x " + dtype_name(dtype) + ")");
        it = storages.emplace(skey, zip.read(static_cast<std::size_t>(idx), &budget)).first;
      }
      st = &it->second;
      by_string.emplace(&skey, st);
    }
    // Every persistent id of one key must declare the storage read: a later
    // one declaring more would let its view past the bytes held.
    if (st->size() != static_cast<std::uint64_t>(storage_bytes))
      throw Error(tname + ": storage '" + entry() + "' holds " + std::to_string(st->size()) + " bytes, expected " +
                  std::to_string(storage_bytes) + " (" + std::to_string(sv.i) + " x " + dtype_name(dtype) + ")");
    std::int64_t needed = 0;  // elements
    if (extent > 0 && !detail::add_ok(tv.i, extent, &needed))
      throw Error(tname + ": invalid view offset " + std::to_string(tv.i));
    std::int64_t needed_bytes = 0;
    if (!detail::mul_ok(needed, static_cast<std::int64_t>(es), &needed_bytes) || needed_bytes > storage_bytes)
      throw Error(tname + ": storage '" + entry() + "' too small: the view (offset " + std::to_string(tv.i) +
                  ", size " + shape_str(shape) + ", stride " + shape_str(stride) + ", " + dtype_name(dtype) +
                  ") needs " + std::to_string(needed) + " x " + std::to_string(es) + " = " +
                  std::to_string(needed_bytes) + " bytes, the storage has " + std::to_string(storage_bytes));
    // A view may repeat its storage (stride 0): the tensor is sized by its
    // shape, checked, and paid for before it is allocated.
    const std::uint64_t bytes = checked_bytes(shape, es, tname);
    budget.take(bytes, tname);

    RawTensor t;
    t.dtype = dtype;
    t.shape = shape;
    t.bytes.resize(static_cast<std::size_t>(bytes));
    detail::strided_copy(st->data(), es, tv.i, shape, stride, t.bytes.data());
    const std::string out_key = detail::strip_module(key);
    if (!out.emplace(out_key, std::move(t)).second)
      throw Error(name + ": " + which + " holds " + detail::quote(out_key) + " twice (with and without 'module.')");
  }
  if (out.empty()) throw Error(name + ": data.pkl: the state dict (" + which + ") holds no tensors");
  return out;
}

}  // namespace

TensorMap read_pth(const std::string& path, const ReadLimits& limits) {
  const std::vector<std::uint8_t> data = read_file(path);
  return read_pth(data.data(), data.size(), path, limits);
}

}  // namespace dfp::io
