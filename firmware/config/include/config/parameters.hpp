#pragma once
// The configuration parameters, declared once: one table per section, each entry with the key,
// type, default, range, unit and a one-line meaning, and the rules between keys named beside it.
//
// Users of the tables:
//   - the loaders (teleop_config.cpp, model_config.cpp) read every key with the range of its
//     entry, and the defaults are the entries' (apply_defaults);
//   - `cr10-teleop --print-parameters` writes the tables of docs/configuration.md from them
//     (write_parameter_docs), and a test fails when the committed file differs;
//   - `cr10-teleop --check` lists the values a configuration sets away from the defaults
//     (write_changed_parameters);
//   - tests walk them: every range endpoint is accepted by the structs' own validate(), the values
//     just outside are refused by validate() and by the loader, and the structs' defaults are the
//     tables'.
// The structs' validate() (control/, firmware/core) stay the last line of defence for values
// set from code; their ranges are the tables' (the test above keeps them so). Rules between keys
// (curvature_min < curvature_max, input_timeout_s >= period_s) are checked in code and listed in
// each Section's `rules`.
//
// Ranges are closed intervals [min, max]; a vector's range applies to each element.
// Configuration time only: nothing here is for the tick.
#include <array>
#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <iosfwd>
#include <span>
#include <string_view>
#include <system_error>
#include <type_traits>

#include "config/yaml_reader.hpp"

namespace cr10::control {
struct Cr10Model;
}  // namespace cr10::control
namespace cr10::hal {
struct GamepadMapping;
struct DobotLinkConfig;
namespace canopen {
struct CanopenConfig;
}  // namespace canopen
}  // namespace cr10::hal

namespace cr10::config {

struct TeleopConfig;

//! Type of a parameter's value in the file.
enum class ParamType : std::uint8_t {
  kReal,     //!< finite number in [min, max]
  kInteger,  //!< integer in [min, max], decimal notation
  kBool,     //!< true | false
  kChoice,   //!< one of `choices`; stored as the index (the enum's value)
  kVector,   //!< `size` numbers, each in [min, max]
  kCustom,   //!< read by its section's own code (text, maps, names); documented here only
};

//! Most choices of one parameter.
inline constexpr std::size_t kMaxChoices = 4;
//! Most elements of a vector parameter.
inline constexpr std::size_t kMaxElements = 6;

//! One parameter of a section whose values live in a `Target` (TeleopConfig, Cr10Model).
template <class Target>
struct Param {
  std::string_view key;  //!< key in its section ("period_s")
  ParamType type;
  int size;                                //!< elements of a kVector, else 1
  std::array<double, kMaxElements> def{};  //!< default (element 0 for scalars; index of choices)
  Range range{0.0, 0.0};                   //!< kReal, kInteger, kVector (each element)
  std::string_view unit;                   //!< SI unit, "units/s" (joystick), "-" for none
  std::string_view meaning;                //!< one line
  std::array<std::string_view, kMaxChoices> choices{};  //!< kChoice, in the enum's order
  //! kCustom: the type shown in the docs ("text", "map"); else "".
  std::string_view custom_type{};
  //! How the default is derived when it is not the plain value ("" for none); also the default's
  //! text of a kCustom entry.
  std::string_view default_note{};
  //! Reads element `i` of the value as a number (bool 0/1, choice index); null for kCustom.
  double (*get)(const Target& target, int i) = nullptr;
  //! Writes element `i`; null for kCustom.
  void (*set)(Target& target, int i, double value) = nullptr;
};

//! One section of a file ("tick", "model.limits") and the rules between its keys.
template <class Target>
struct Section {
  std::string_view path;     //!< key path from the file's root; "" for the top level
  std::string_view meaning;  //!< one line
  std::span<const Param<Target>> params;
  std::span<const std::string_view> rules;  //!< checked in code; text for the docs
};

//! Sections of config/cr10_teleop.yaml whose values live in TeleopConfig, in file order.
[[nodiscard]] std::span<const Section<TeleopConfig>> teleop_sections() noexcept;
//! Sections of the `model:` map (config/cr10_model.yaml, or inline): `model`, `model.limits`.
[[nodiscard]] std::span<const Section<control::Cr10Model>> model_sections() noexcept;

//! The sections whose values live in the device and link structs of hal_codec (their ranges
//! are those structs' own, declared once beside them): `joystick.gamepad`, `link.dobot`,
//! `link.can`. TeleopConfig holds the loaded values (gamepad, dobot, can).
[[nodiscard]] const Section<hal::GamepadMapping>& gamepad_section() noexcept;
[[nodiscard]] const Section<hal::DobotLinkConfig>& dobot_section() noexcept;
[[nodiscard]] const Section<hal::canopen::CanopenConfig>& can_section() noexcept;

//! The section at `path`. Throws std::logic_error if there is none (a programming error).
[[nodiscard]] const Section<TeleopConfig>& teleop_section(std::string_view path);
[[nodiscard]] const Section<control::Cr10Model>& model_section(std::string_view path);
//! The entry `key` of `section`. Throws std::logic_error if there is none.
template <class Target>
[[nodiscard]] const Param<Target>& param(const Section<Target>& section, std::string_view key);

//! Reads every non-custom key of `section` that the map `s` gives into `target`, with the range
//! of its entry; an absent key leaves `target` unchanged. Marks every key of the section (custom
//! ones included) as known for finish(). Throws ConfigError (file:line: key path: reason).
template <class Target>
void read_parameters(const YamlReader& s, const Section<Target>& section, Target& target);

//! Sets every non-custom parameter of `section` in `target` to its default.
template <class Target>
void apply_defaults(const Section<Target>& section, Target& target);

//! Writes the parameter tables of docs/configuration.md (Markdown, between its markers).
void write_parameter_docs(std::ostream& out);

//! Writes one line per parameter of `config` whose value differs from its default:
//! "tick.period_s = 0.004 s (default 0.008, range [0.001, 0.05])". Nothing if none differs.
void write_changed_parameters(std::ostream& out, const TeleopConfig& config);

//! The marker lines around the generated part of docs/configuration.md.
inline constexpr std::string_view kDocsBeginMarker =
    "<!-- parameters: generated by `cr10-teleop --print-parameters`; do not edit by hand -->";
inline constexpr std::string_view kDocsEndMarker = "<!-- parameters: end -->";

// ---- Building the tables (used by parameters.cpp; exposed for tests of other targets). ----

namespace detail {

template <class>
struct MemberClass;
template <class C, class M>
struct MemberClass<M C::*> {
  using type = C;
};

//! obj.*First.*Rest...: a member reached through nested members.
template <auto First, auto... Rest, class Object>
constexpr auto& member(Object& obj) noexcept {
  if constexpr (sizeof...(Rest) == 0) {
    return obj.*First;
  } else {
    return member<Rest...>(obj.*First);
  }
}

template <class V>
double to_number(const V& v, int i) noexcept {
  if constexpr (std::is_same_v<V, float>) {
    // The float's shortest decimal form read as a double: a field stored as 0.1F reads 0.1,
    // the number the file and the table wrote, not 0.100000001.
    (void)i;
    char buf[32];
    const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v);
    double d = static_cast<double>(v);
    if (ec == std::errc{}) {
      (void)std::from_chars(buf, end, d);
    }
    return d;
  } else if constexpr (std::is_enum_v<V>) {
    return static_cast<double>(static_cast<std::underlying_type_t<V>>(v));
  } else if constexpr (std::is_arithmetic_v<V>) {
    (void)i;
    return static_cast<double>(v);
  } else {
    return static_cast<double>(v[i]);  // an Eigen vector
  }
}

template <class V>
void from_number(V& v, int i, double x) noexcept {
  if constexpr (std::is_enum_v<V>) {
    v = static_cast<V>(static_cast<std::underlying_type_t<V>>(x));
  } else if constexpr (std::is_same_v<V, bool>) {
    v = x != 0.0;
  } else if constexpr (std::is_integral_v<V>) {
    v = static_cast<V>(std::llround(x));
  } else if constexpr (std::is_arithmetic_v<V>) {
    v = static_cast<V>(x);
  } else {
    v[i] = x;  // an Eigen vector
  }
}

template <auto First, auto... Rest>
struct Field {
  using Target = typename MemberClass<decltype(First)>::type;
  static double get(const Target& t, int i) noexcept {
    return to_number(member<First, Rest...>(t), i);
  }
  static void set(Target& t, int i, double x) noexcept {
    from_number(member<First, Rest...>(t), i, x);
  }
};

template <auto First, auto... Rest>
using TargetOf = typename Field<First, Rest...>::Target;

}  // namespace detail

//! A real parameter at the member path First.Rest... of its target.
template <auto First, auto... Rest>
constexpr Param<detail::TargetOf<First, Rest...>> real(std::string_view key, double def,
                                                       Range range, std::string_view unit,
                                                       std::string_view meaning,
                                                       std::string_view default_note = {}) {
  using F = detail::Field<First, Rest...>;
  return {.key = key,
          .type = ParamType::kReal,
          .size = 1,
          .def = {def},
          .range = range,
          .unit = unit,
          .meaning = meaning,
          .default_note = default_note,
          .get = &F::get,
          .set = &F::set};
}

//! An integer parameter.
template <auto First, auto... Rest>
constexpr Param<detail::TargetOf<First, Rest...>> integer(std::string_view key, double def,
                                                          Range range, std::string_view unit,
                                                          std::string_view meaning) {
  using F = detail::Field<First, Rest...>;
  return {.key = key,
          .type = ParamType::kInteger,
          .size = 1,
          .def = {def},
          .range = range,
          .unit = unit,
          .meaning = meaning,
          .get = &F::get,
          .set = &F::set};
}

//! A boolean parameter.
template <auto First, auto... Rest>
constexpr Param<detail::TargetOf<First, Rest...>> boolean(std::string_view key, bool def,
                                                          std::string_view meaning) {
  using F = detail::Field<First, Rest...>;
  return {.key = key,
          .type = ParamType::kBool,
          .size = 1,
          .def = {def ? 1.0 : 0.0},
          .range = {0.0, 1.0},
          .unit = "-",
          .meaning = meaning,
          .get = &F::get,
          .set = &F::set};
}

//! A choice among `choices` (in the order of the enum's values); `def` is one of them.
template <auto First, auto... Rest>
constexpr Param<detail::TargetOf<First, Rest...>> choice(
    std::string_view key, std::string_view def, std::array<std::string_view, kMaxChoices> choices,
    std::string_view meaning) {
  using F = detail::Field<First, Rest...>;
  double index = -1.0;
  double count = 0.0;
  for (std::size_t i = 0; i < choices.size(); ++i) {
    if (!choices[i].empty() && choices[i] == def) {
      index = static_cast<double>(i);
    }
    count += choices[i].empty() ? 0.0 : 1.0;
  }
  if (index < 0.0) {
    throw "choice(): the default is not one of the choices";  // fails the constant evaluation
  }
  return {.key = key,
          .type = ParamType::kChoice,
          .size = 1,
          .def = {index},
          .range = {0.0, count - 1.0},  // the valid indices
          .unit = "-",
          .meaning = meaning,
          .choices = choices,
          .get = &F::get,
          .set = &F::set};
}

//! A vector of N numbers.
template <int N, auto First, auto... Rest>
constexpr Param<detail::TargetOf<First, Rest...>> vector(std::string_view key,
                                                         std::array<double, kMaxElements> def,
                                                         Range range, std::string_view unit,
                                                         std::string_view meaning) {
  static_assert(N >= 1 && N <= static_cast<int>(kMaxElements));
  using F = detail::Field<First, Rest...>;
  return {.key = key,
          .type = ParamType::kVector,
          .size = N,
          .def = def,
          .range = range,
          .unit = unit,
          .meaning = meaning,
          .get = &F::get,
          .set = &F::set};
}

//! A key read by its section's own code; `type` and `default_text` are for the docs.
template <class Target>
constexpr Param<Target> custom(std::string_view key, std::string_view type,
                               std::string_view default_text, std::string_view meaning) {
  return {.key = key,
          .type = ParamType::kCustom,
          .size = 1,
          .unit = "-",
          .meaning = meaning,
          .custom_type = type,
          .default_note = default_text};
}

}  // namespace cr10::config
