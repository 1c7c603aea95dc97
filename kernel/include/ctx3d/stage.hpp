// ctx3d — what a stage author writes against.
//
// A stage is a class with a static spec() (its ports and parameters) and a run(Context&).
// The kernel validates graphs against specs, maps per-scene stages over every scene in
// parallel, and hands each run a Context with its inputs, parameters and outputs.
// A fresh stage object is made for every run, so a stage needs no locking.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <type_traits>
#include <utility>
#include <variant>
#include <vector>

#include "ctx3d/data.hpp"

namespace ctx3d {

// ---- typed handles --------------------------------------------------------------------
// A port or parameter declared once, as a constant of the stage class, and used both in
// spec() and in run(), so the two cannot disagree: the port's type comes from T (its
// kType), a misspelt handle does not compile, and neither does reading it as another type.
//   static constexpr In<Scalar> kX{"x"};      static constexpr Out<Scalar> kY{"y"};
//   static constexpr Par<double> kFactor{"factor"};
//   spec():  .input(kX, "...").output(kY, "...").param(Param::Float(kFactor, 2.0))
//   run():   ctx.in(kX), ctx.get(kFactor), ctx.out(kY, value)
template <class T>
struct In {  // one value per run (optional_input: may be unconnected, ctx.in gives null)
  const char* name;
};
template <class T>
struct Gather {  // every scene's value at once
  const char* name;
};
template <class T>
struct Out {  // output / many_output
  const char* name;
};
template <class T>
struct Par {  // long long, int, std::size_t, double, float, bool, std::string, std::vector<std::string|double>
  const char* name;
};

// ---- parameters --------------------------------------------------------------------
enum class ParamType { Int, Float, Bool, String, Path, Enum, List };
CTX3D_API const char* to_string(ParamType t);

struct ParamSpec {
  std::string name;
  ParamType type = ParamType::String;
  std::optional<std::string> def;  // no default: the graph must set it
  std::string unit;                // "m", "deg", "1", ... ("" when not a quantity)
  std::optional<double> min, max;  // inclusive range for Int/Float (and List elements)
  std::vector<std::string> choices;  // Enum values; for a List of strings, the allowed elements (empty: any)
  ParamType element = ParamType::String;  // List element type (Int, Float or String)
  std::string doc;

  // Builders read like a declaration: Param::Float("radius", 0.03).unit("m").range(0, 1).doc("...")
  ParamSpec& with_unit(std::string u) { unit = std::move(u); return *this; }
  ParamSpec& range(double lo, double hi) { min = lo; max = hi; return *this; }
  ParamSpec& at_least(double lo) { min = lo; return *this; }
  ParamSpec& describe(std::string d) { doc = std::move(d); return *this; }
  ParamSpec& required() { def.reset(); return *this; }
  // A list whose elements come from a fixed vocabulary: a typo is a graph error, with the
  // nearest name, before anything runs.
  ParamSpec& elements_from(std::vector<std::string> c) { choices = std::move(c); return *this; }
};

namespace Param {
CTX3D_API std::string format_number(double v);
inline ParamSpec make(std::string n, ParamType t, std::optional<std::string> d) {
  ParamSpec p;
  p.name = std::move(n);
  p.type = t;
  p.def = std::move(d);
  return p;
}
inline ParamSpec Int(std::string n, long long d) { return make(std::move(n), ParamType::Int, std::to_string(d)); }
inline ParamSpec Float(std::string n, double d) { return make(std::move(n), ParamType::Float, format_number(d)); }
inline ParamSpec Bool(std::string n, bool d) { return make(std::move(n), ParamType::Bool, d ? "true" : "false"); }
inline ParamSpec String(std::string n, std::string d) { return make(std::move(n), ParamType::String, std::move(d)); }
inline ParamSpec Path(std::string n, std::string d) { return make(std::move(n), ParamType::Path, std::move(d)); }
inline ParamSpec Enum(std::string n, std::string d, std::vector<std::string> choices) {
  auto p = make(std::move(n), ParamType::Enum, std::move(d));
  p.choices = std::move(choices);
  return p;
}
inline ParamSpec List(std::string n, std::string d, ParamType element = ParamType::String) {
  auto p = make(std::move(n), ParamType::List, std::move(d));
  p.element = element;
  return p;
}
// The same, from a typed handle: the handle's C++ type must fit the parameter's type.
template <class I, class = std::enable_if_t<std::is_integral_v<I> && !std::is_same_v<I, bool>>>
ParamSpec Int(Par<I> h, long long d) { return Int(h.name, d); }
template <class F, class = std::enable_if_t<std::is_floating_point_v<F>>>
ParamSpec Float(Par<F> h, double d) { return Float(h.name, d); }
inline ParamSpec Bool(Par<bool> h, bool d) { return Bool(h.name, d); }
inline ParamSpec String(Par<std::string> h, std::string d) { return String(h.name, std::move(d)); }
inline ParamSpec Path(Par<std::string> h, std::string d) { return Path(h.name, std::move(d)); }
inline ParamSpec Enum(Par<std::string> h, std::string d, std::vector<std::string> choices) {
  return Enum(h.name, std::move(d), std::move(choices));
}
inline ParamSpec List(Par<std::vector<std::string>> h, std::string d, ParamType element = ParamType::String) {
  return List(h.name, std::move(d), element);
}
// A list of numbers read as doubles (ctx.get gives std::vector<double>): its elements are
// checked as Float at validation, so a non-number is a graph error, not a run-time throw.
inline ParamSpec List(Par<std::vector<double>> h, std::string d) { return List(h.name, std::move(d), ParamType::Float); }
}  // namespace Param

// A validated parameter value. The canonical text is what the cache key and manifest use.
class ParamValue {
 public:
  using Variant = std::variant<long long, double, bool, std::string, std::vector<std::string>>;
  ParamValue() = default;
  ParamValue(std::string text, Variant v) : text_(std::move(text)), v_(std::move(v)) {}
  const std::string& text() const { return text_; }
  const Variant& variant() const { return v_; }

  template <class T>
  T as() const;

 private:
  std::string text_;
  Variant v_;
};

template <>
inline long long ParamValue::as<long long>() const { return std::get<long long>(v_); }
template <>
inline int ParamValue::as<int>() const { return static_cast<int>(std::get<long long>(v_)); }
template <>
inline std::size_t ParamValue::as<std::size_t>() const { return static_cast<std::size_t>(std::get<long long>(v_)); }
template <>
inline double ParamValue::as<double>() const {
  if (auto* i = std::get_if<long long>(&v_)) return static_cast<double>(*i);
  return std::get<double>(v_);
}
template <>
inline float ParamValue::as<float>() const { return static_cast<float>(as<double>()); }
template <>
inline bool ParamValue::as<bool>() const { return std::get<bool>(v_); }
template <>
inline std::string ParamValue::as<std::string>() const { return std::get<std::string>(v_); }
template <>
inline std::vector<std::string> ParamValue::as<std::vector<std::string>>() const {
  return std::get<std::vector<std::string>>(v_);
}
template <>
inline std::vector<double> ParamValue::as<std::vector<double>>() const {
  std::vector<double> out;
  for (auto& s : std::get<std::vector<std::string>>(v_)) out.push_back(std::stod(s));
  return out;
}

// ---- ports -------------------------------------------------------------------------
struct PortSpec {
  std::string name;
  std::string type;  // a port-type name, or "any" (inputs only: accepts every type)
  std::string doc;
  bool optional = false;  // input may stay unconnected / output may stay empty
  bool gather = false;    // input: receive every scene's value at once (no mapping)
  bool many = false;      // output: the stage emits one value per key (a scene source)
  // Chunks (Context::chunk_rows): an output the stage can hand over in parts, or an input
  // it can read in parts; the kernel uses them where both ends of a wire can.
  bool chunks = false;
  // A gather the stage reads one scene at a time (Context::each): the kernel may keep the
  // scenes out of memory (written to disk) until each() hands them over, so a gather of
  // many scenes' samples holds one scene, not all (RunOptions::spill).
  bool one_by_one = false;
};

// ---- the stage's declaration --------------------------------------------------------
struct StageSpec {
  std::string name;
  std::string doc;
  std::string version = "1";  // bump when outputs change for the same inputs (cache key)
  std::vector<PortSpec> inputs, outputs;
  std::vector<ParamSpec> params;
  bool cacheable = true;  // false for stages with side effects beyond their outputs
  // false: the cache never holds this stage's outputs; a later run remakes them from its
  // (cached) inputs, and the nodes after it are reused as before. For a stage whose outputs
  // are about as large as its inputs and quicker to remake than to read back (a join of two
  // sample sets), which would otherwise take half a cache. It must read no files: its
  // digest is then known before it runs, which --explain relies on.
  bool stored = true;
  // true for stages that draw random numbers from ctx.seed(): only their cache key holds
  // the graph seed and the node id; every other stage's key is its content (stage,
  // plugin, parameters, inputs), so a renamed or re-prefixed node reuses its entry.
  bool seeded = false;

  StageSpec() = default;
  StageSpec(std::string n, std::string d) : name(std::move(n)), doc(std::move(d)) {}
  StageSpec& input(std::string n, std::string type, std::string d) {
    inputs.push_back({std::move(n), std::move(type), std::move(d)});
    return *this;
  }
  StageSpec& optional_input(std::string n, std::string type, std::string d) {
    input(std::move(n), std::move(type), std::move(d)).inputs.back().optional = true;
    return *this;
  }
  StageSpec& gather_input(std::string n, std::string type, std::string d) {
    input(std::move(n), std::move(type), std::move(d)).inputs.back().gather = true;
    return *this;
  }
  // A gather input that may stay unconnected (the stage checks ctx.connected(port)).
  StageSpec& optional_gather_input(std::string n, std::string type, std::string d) {
    gather_input(std::move(n), std::move(type), std::move(d)).inputs.back().optional = true;
    return *this;
  }
  StageSpec& output(std::string n, std::string type, std::string d) {
    outputs.push_back({std::move(n), std::move(type), std::move(d)});
    return *this;
  }
  StageSpec& many_output(std::string n, std::string type, std::string d) {
    output(std::move(n), std::move(type), std::move(d)).outputs.back().many = true;
    return *this;
  }
  // From typed handles (see In/Gather/Out above): the port type is T::kType.
  template <class T>
  StageSpec& input(In<T> h, std::string d) { return input(h.name, T::kType, std::move(d)); }
  template <class T>
  StageSpec& optional_input(In<T> h, std::string d) { return optional_input(h.name, T::kType, std::move(d)); }
  template <class T>
  StageSpec& gather_input(Gather<T> h, std::string d) { return gather_input(h.name, T::kType, std::move(d)); }
  template <class T>
  StageSpec& optional_gather_input(Gather<T> h, std::string d) {
    return optional_gather_input(h.name, T::kType, std::move(d));
  }
  template <class T>
  StageSpec& output(Out<T> h, std::string d) { return output(h.name, T::kType, std::move(d)); }
  template <class T>
  StageSpec& many_output(Out<T> h, std::string d) { return many_output(h.name, T::kType, std::move(d)); }
  StageSpec& param(ParamSpec p) {
    params.push_back(std::move(p));
    return *this;
  }
  // The named output (or input) may go in chunks: see Context::chunk_rows / next_chunk.
  StageSpec& chunkable_output(const std::string& port) { return mark_chunks(outputs, port); }
  StageSpec& chunkable_input(const std::string& port) { return mark_chunks(inputs, port); }
  template <class T>
  StageSpec& chunkable_output(Out<T> h) { return mark_chunks(outputs, h.name); }
  template <class T>
  StageSpec& chunkable_input(In<T> h) { return mark_chunks(inputs, h.name); }
  // The gather input is read with Context::each, one scene at a time (PortSpec::one_by_one).
  template <class T>
  StageSpec& gathered_one_by_one(Gather<T> h) {
    for (auto& p : inputs)
      if (p.name == h.name && p.gather) {
        p.one_by_one = true;
        return *this;
      }
    throw Error("stage " + name + ": no gather input '" + std::string(h.name) + "' to read one by one");
  }
  StageSpec& with_version(std::string v) { version = std::move(v); return *this; }
  StageSpec& not_cacheable() { cacheable = false; return *this; }
  StageSpec& not_stored() { stored = false; return *this; }
  StageSpec& uses_seed() { seeded = true; return *this; }

 private:
  StageSpec& mark_chunks(std::vector<PortSpec>& ports, const std::string& port) {
    for (auto& p : ports)
      if (p.name == port) {
        p.chunks = true;
        return *this;
      }
    throw Error("stage " + name + ": no port '" + port + "' to mark chunkable");
  }
};

// Thrown by Context::progress() when the run is being stopped (another node failed).
struct CTX3D_API Cancelled : std::exception {
  const char* what() const noexcept override { return "cancelled"; }
};

// Thrown by the Context when a stage uses it against its own declaration: reads a port or
// parameter it does not declare, or as another type, gives an output a value of another
// type, and so on. The run reports it as a broken contract (RunError::Kind::Contract), not
// as bad data: the stage's code is wrong, not its input.
struct CTX3D_API ContractError : Error {
  using Error::Error;
};

// ---- what a running stage sees -------------------------------------------------------
class CTX3D_API Context {
 public:
  virtual ~Context();

  // Identity of this run: node id, and the scene key when mapped ("" otherwise).
  virtual const std::string& node_id() const = 0;
  virtual const std::string& key() const = 0;
  // Deterministic seed per (graph seed, node, key): independent of --jobs.
  virtual uint64_t seed() const = 0;
  // Threads this stage may use for its own parallel loops.
  virtual int threads() const = 0;

  // Inputs. input_data: the value for this run (null if an optional input is unconnected).
  virtual DataPtr input_data(const std::string& port) const = 0;
  // Gather inputs: every value with its key, in upstream order.
  virtual std::vector<std::pair<std::string, DataPtr>> gather_data(const std::string& port) const = 0;
  virtual bool connected(const std::string& port) const = 0;
  virtual const ParamValue& param(const std::string& name) const = 0;

  // Outputs. output(): the value of this run; emit(): one value per key (many-outputs).
  virtual void output(const std::string& port, DataPtr value) = 0;
  virtual void emit(const std::string& port, const std::string& key, DataPtr value) = 0;
  // A file for the run folder: write to the returned (temporary) path; the kernel
  // renames it to `relative` only when the run succeeds.
  virtual std::string output_file(const std::string& relative) = 0;
  // Declare a file this run reads: it is hashed into the manifest and the cache
  // re-checks it before reusing this node's results.
  virtual void read_file(const std::string& path) = 0;

  // Reporting. progress() throws Cancelled when the run is being stopped.
  virtual void progress(double done, double total) = 0;
  virtual void log(const std::string& message) = 0;
  virtual void warn(const std::string& message) = 0;
  virtual void metric(const std::string& name, double value) = 0;
  virtual void info(const std::string& name, const std::string& value) = 0;

  // Whether anything will read the item emit(port, key, ...) would give. False only in a
  // --shard run, for a scene of another shard, when every user of this node reads it scene
  // by scene: a reader or generator skips making such a scene, so a shard reads or makes
  // only its own.
  virtual bool wanted(const std::string& key) const { return !key.empty(); }

  // Scenes made when first read (a source of many scenes, such as a reader). emits_later
  // (port) true means the kernel keeps emit_later() items as recipes and makes each when a
  // per-scene reader first needs it, so a run holds the scenes being worked on, not every
  // scene; false (the default, and where a node gathers the port whole): emit_later makes
  // the value now, as emit() would. `make` runs after run() has returned, on the reading
  // task's thread, perhaps once per reader: it must not use the Context or the Stage
  // (copy what it needs) and must give the same value each time. `summary` stands for the
  // value in logs and the manifest. `files` (each declared with read_file too) and `recipe`
  // (whatever else decides the value: its scene-list line, say) are what the value is made
  // from: its digest is theirs and the node's parameters', so adding a scene to a list
  // leaves the other scenes' digests, and what is computed from them, as they were.
  virtual bool emits_later(const std::string& /*port*/) const { return false; }
  virtual void emit_later(const std::string& port, const std::string& key, std::function<DataPtr()> make,
                          const std::string& /*summary*/ = "", const std::vector<std::string>& /*files*/ = {},
                          const std::string& /*recipe*/ = "") {
    emit(port, key, make());
  }

  // Chunks (`ctx3d run --chunks N`): a scene's value handed from one stage to the next in
  // parts, so neither holds it whole (a big scene's samples). Used only where the output
  // and its one reader are both chunkable (StageSpec::chunkable_output/_input).
  // Writer: chunk_rows(port) > 0 means "give this output as output_chunk() calls of about
  // this many rows, in order" (output() then is not called for it; a stage that calls it
  // anyway hands one chunk). 0: output() as usual.
  virtual std::size_t chunk_rows(const std::string& /*port*/) const { return 0; }
  virtual void output_chunk(const std::string& port, DataPtr value) {
    throw ContractError("output_chunk('" + port + "'): this run does not take chunks (check chunk_rows first)");
  }
  // Reader: chunked(port) true means "read this input with next_chunk() until it returns
  // null" (input_data() is null for it); the chunks concatenated are the value it would
  // have had whole.
  virtual bool chunked(const std::string& /*port*/) const { return false; }
  virtual DataPtr next_chunk(const std::string& port) {
    throw ContractError("next_chunk('" + port + "'): this input does not come in chunks (check chunked first)");
  }

  // A gather input's values one at a time, in upstream order, each made (read back from
  // disk, if the kernel spilled it) just before fn sees it and let go after: a stage that
  // keeps only what it needs of each scene holds one scene at a time. May be called more
  // than once (a second pass reads the scenes again).
  virtual void each_gathered(const std::string& port, const std::function<void(const std::string&, DataPtr)>& fn) const {
    for (auto& kv : gather_data(port)) fn(kv.first, kv.second);
  }

  // Typed conveniences.
  template <class T>
  T get(const std::string& name) const {
    const auto& v = param(name);
    try {
      return v.as<T>();
    } catch (const std::bad_variant_access&) {
      throw ContractError("parameter '" + name + "' (value '" + v.text() + "') is read as another C++ type than its declared one");
    }
  }
  template <class T>
  T get(Par<T> h) const { return get<T>(h.name); }
  template <class T>
  std::shared_ptr<const T> in(In<T> h) const { return input<T>(h.name); }
  template <class T>
  bool connected(In<T> h) const { return connected(std::string(h.name)); }
  template <class T>
  std::vector<std::pair<std::string, std::shared_ptr<const T>>> all(Gather<T> h) const { return gather<T>(h.name); }
  template <class T>
  bool connected(Gather<T> h) const { return connected(std::string(h.name)); }
  // fn(key, const T&) for every scene of the gather, one at a time (each_gathered).
  template <class T, class F>
  void each(Gather<T> h, F&& fn) const {
    each_gathered(h.name, [&](const std::string& key, DataPtr d) {
      auto t = data_cast<T>(d);
      if (!t)
        throw ContractError("input '" + std::string(h.name) + "' holds a '" + d->type_name() + "', expected '" + T::kType + "'");
      fn(key, *t);
    });
  }
  template <class T, class V>
  void out(Out<T> h, std::shared_ptr<V> value) {
    static_assert(std::is_base_of_v<T, std::remove_const_t<V>>, "the value is not of the output's type");
    output(h.name, std::move(value));
  }
  template <class T, class V>
  void out(Out<T> h, const std::string& key, std::shared_ptr<V> value) {
    static_assert(std::is_base_of_v<T, std::remove_const_t<V>>, "the value is not of the output's type");
    emit(h.name, key, std::move(value));
  }

  // Chunks and values made later, by handle.
  template <class T>
  std::size_t chunk_rows(Out<T> h) const { return chunk_rows(std::string(h.name)); }
  template <class T, class V>
  void output_chunk(Out<T> h, std::shared_ptr<V> value) {
    static_assert(std::is_base_of_v<T, std::remove_const_t<V>>, "the chunk is not of the output's type");
    output_chunk(h.name, std::move(value));
  }
  template <class T>
  bool chunked(In<T> h) const { return chunked(std::string(h.name)); }
  template <class T>
  std::shared_ptr<const T> next_chunk(In<T> h) {  // null after the last chunk
    auto d = next_chunk(std::string(h.name));
    if (!d) return nullptr;
    auto t = data_cast<T>(d);
    if (!t)
      throw ContractError("a chunk of input '" + std::string(h.name) + "' holds a '" + d->type_name() + "', expected '" +
                          T::kType + "'");
    return t;
  }
  template <class T>
  bool emits_later(Out<T> h) const { return emits_later(std::string(h.name)); }
  template <class T>
  void emit_later(Out<T> h, const std::string& key, std::function<DataPtr()> make, const std::string& summary = "",
                  const std::vector<std::string>& files = {}, const std::string& recipe = "") {
    emit_later(std::string(h.name), key, std::move(make), summary, files, recipe);
  }

  template <class T>
  std::shared_ptr<const T> input(const std::string& port) const {
    auto d = input_data(port);
    if (!d) return nullptr;
    auto t = data_cast<T>(d);
    if (!t)
      throw ContractError("input '" + port + "' holds a '" + d->type_name() + "', expected '" + T::kType + "'");
    return t;
  }
  template <class T>
  std::vector<std::pair<std::string, std::shared_ptr<const T>>> gather(const std::string& port) const {
    std::vector<std::pair<std::string, std::shared_ptr<const T>>> out;
    for (auto& kv : gather_data(port)) {
      auto t = data_cast<T>(kv.second);
      if (!t)
        throw ContractError("input '" + port + "' holds a '" + kv.second->type_name() + "', expected '" + T::kType + "'");
      out.emplace_back(kv.first, t);
    }
    return out;
  }
};

class CTX3D_API Stage {
 public:
  virtual ~Stage();
  virtual void run(Context& ctx) = 0;
};

}  // namespace ctx3d
