"""A program as one C++17 header (``<cmath>`` and ``<limits>`` only): ``decide(inputs, start) -> Action``.

Takes: a :class:`~ldips.export.common.Program` and a namespace name.
Returns: the header's text: ``enum class Action``, ``struct Vec2``, ``struct
Inputs`` (units in comments) and ``inline Action decide(const Inputs&,
Action)``. The operators are written out in the evaluator's order of IEEE
operations; the header refuses ``-ffast-math`` (which breaks NaN and
infinity semantics) and asks for ``-ffp-contract=off`` (a fused multiply-add
rounds ``a*b + c`` once where the evaluator rounds twice).
"""

from __future__ import annotations

import re
from collections.abc import Mapping

from ldips.export.common import Program, Renderer, Syntax, unit_comment
from ldips.lang.types import Type

#: C++ keywords and the names the header defines (an identifier among them gets a ``_`` suffix).
RESERVED = frozenset("""
alignas alignof and and_eq asm auto bitand bitor bool break case catch char char8_t char16_t char32_t class
compl concept const consteval constexpr constinit const_cast continue co_await co_return co_yield decltype
default delete do double dynamic_cast else enum explicit export extern false float for friend goto if inline
int long mutable namespace new noexcept not not_eq nullptr operator or or_eq private protected public register
reinterpret_cast requires return short signed sizeof static static_assert static_cast struct switch template
this thread_local throw true try typedef typeid typename union unsigned using virtual void volatile wchar_t
while xor xor_eq Action Vec2 Inputs decide detail in start std
""".split())

_HELPERS = """\
namespace detail {
// The language's semantics: a comparison with a NaN or infinite side is false.
inline bool lt(double a, double b) { return std::isfinite(a) && std::isfinite(b) && a < b; }
inline bool gt(double a, double b) { return std::isfinite(a) && std::isfinite(b) && a > b; }
inline bool le(double a, double b) { return std::isfinite(a) && std::isfinite(b) && a <= b; }
inline bool ge(double a, double b) { return std::isfinite(a) && std::isfinite(b) && a >= b; }
// IEEE: x / 0 is +-inf, 0 / 0 is NaN; sqrt of a negative number is NaN.
inline double div(double a, double b) { return a / b; }
inline double sq(double a) { return a * a; }
inline Vec2 add(Vec2 u, Vec2 v) { return {u.x + v.x, u.y + v.y}; }
inline Vec2 sub(Vec2 u, Vec2 v) { return {u.x - v.x, u.y - v.y}; }
inline Vec2 neg(Vec2 v) { return {-v.x, -v.y}; }
inline Vec2 scale(double k, Vec2 v) { return {k * v.x, k * v.y}; }
inline Vec2 scale(Vec2 v, double k) { return {v.x * k, v.y * k}; }
inline Vec2 vdiv(Vec2 v, double k) { return {v.x / k, v.y / k}; }
inline double norm(Vec2 v) { return std::sqrt(v.x * v.x + v.y * v.y); }
inline double dist(Vec2 u, Vec2 v) { const double dx = u.x - v.x, dy = u.y - v.y; return std::sqrt(dx * dx + dy * dy); }
inline double dot(Vec2 u, Vec2 v) { return u.x * v.x + u.y * v.y; }
inline double cross(Vec2 u, Vec2 v) { return u.x * v.y - u.y * v.x; }
inline double angle(Vec2 v) { return std::atan2(v.y, v.x); }
}  // namespace detail"""

SYNTAX = Syntax(
    inputs="in.{}", action="Action::{}", component=("{}.x", "{}.y"), true="true", false="false",
    not_="!{}", and_="&&", or_="||",
    calls={"<": "detail::lt", ">": "detail::gt", "<=": "detail::le", ">=": "detail::ge", "div": "detail::div",
           "vdiv": "detail::vdiv", "vadd": "detail::add", "vsub": "detail::sub", "vneg": "detail::neg",
           "scale": "detail::scale", "scale_r": "detail::scale", "norm": "detail::norm", "dist": "detail::dist",
           "dot": "detail::dot", "cross": "detail::cross", "angle": "detail::angle", "sqrt": "std::sqrt",
           "sin": "std::sin", "cos": "std::cos", "abs": "std::fabs", "sq": "detail::sq"},
)


def namespace_for(name: str) -> str:
    """A namespace from a file name: ``attacker_ref.asp`` -> ``attacker_ref``."""
    stem = re.sub(r"\.[^./]*$", "", name.rsplit("/", 1)[-1])
    ident = re.sub(r"[^A-Za-z0-9_]", "_", stem) or "policy"
    if ident[0].isdigit():
        ident = "p_" + ident
    return ident + "_" if ident in RESERVED else ident


def render(program: Program, types: Mapping[str, Type], namespace: str) -> str:
    """The header's text; ``types``: the header's input types."""
    guard = f"LDIPS_POLICY_{namespace.upper()}_HPP"
    out = [f"// {ln}" if ln else "//" for ln in program.header_lines("cpp")]
    out += ["//",
            "// C++17, standard library only. Compile with -ffp-contract=off (GCC, Clang) so that",
            "// a*b + c is rounded twice as the evaluator rounds it; never with -ffast-math.",
            "// Use: #include this file; ldips_ns::Inputs in{...}; ldips_ns::decide(in, start).".replace(
                "ldips_ns", namespace),
            f"#ifndef {guard}", f"#define {guard}", "", "#include <cmath>", "#include <limits>", "",
            "#if defined(__FAST_MATH__)",
            '#error "this policy needs IEEE NaN and infinity semantics: do not compile it with -ffast-math"',
            "#endif",
            "#if defined(__clang__)", "#pragma clang fp contract(off)", "#endif", "",
            'static_assert(std::numeric_limits<double>::is_iec559, "IEEE 754 doubles are required");', "",
            f"namespace {namespace} {{", "",
            "// The actions, in the order of the program's `actions` line.",
            "enum class Action : int { " + ", ".join(f"{ident} = {i}" for i, (_, ident) in enumerate(program.actions))
            + " };", "",
            "struct Vec2 {", "    double x;", "    double y;", "};", "",
            "// The state the policy reads (units in the comments).", "struct Inputs {"]
    for f in program.fields:
        typ = {"vec": "Vec2", "num": "double", "bool": "bool"}[f.kind]
        comment = unit_comment(f)
        out.append(f"    {typ} {f.ident};" + (f"  // {comment}" if comment else ""))
    out += ["};", "", _HELPERS, "",
            "// The action to take next in state `in` while executing `start`.",
            "inline Action decide(const Inputs& in, Action start) {", "    (void)in;", "    (void)start;"]
    r = Renderer(program, types, SYNTAX)
    for b in program.policy.branches:
        out.append(f"    if ({r.cond(b.cond)}) return Action::{program.action(b.action)};")
    out += [f"    return Action::{program.action(program.policy.default)};", "}", "",
            f"}}  // namespace {namespace}", "", _main(program, namespace), "", f"#endif  // {guard}"]
    return "\n".join(out) + "\n"


def _main(program: Program, ns: str) -> str:
    """A ``main`` (compiled only with ``-DLDIPS_POLICY_MAIN``) that decides every row of
    a demonstration CSV read on standard input and prints one action per row."""
    columns = ["start"]
    fill = []
    for f in program.fields:
        if f.kind == "vec":
            columns += [f"{f.name}.x", f"{f.name}.y"]
            fill.append(f"in.{f.ident} = {ns}::Vec2{{num(cells, col[{len(columns) - 2}]), num(cells, col[{len(columns) - 1}])}};")
        else:
            columns.append(f.name)
            get = "boolean" if f.kind == "bool" else "num"
            fill.append(f"in.{f.ident} = {get}(cells, col[{len(columns) - 1}]);")
    names = ", ".join(f'"{a}"' for a, _ in program.actions)
    wanted = ", ".join(f'"{c}"' for c in columns)
    body = "\n".join(f"        {line}" for line in fill)
    return f"""\
#ifdef LDIPS_POLICY_MAIN
// A command-line filter: c++ -std=c++17 -O2 -ffp-contract=off -DLDIPS_POLICY_MAIN -x c++ THIS_FILE -o policy
// ./policy < DEMOS.csv prints, for each row of a demonstration CSV (ldips's format: a header row
// naming `start` and each input's columns, units in brackets ignored), the action decide() chooses.
#include <cstdlib>
#include <iostream>
#include <string>
#include <vector>

namespace {{
void split(const std::string& line, std::vector<std::string>& out) {{
    out.assign(1, std::string());
    for (char c : line) {{
        if (c == ',') out.emplace_back();
        else if (c != '\\r') out.back() += c;
    }}
}}
[[maybe_unused]] double num(const std::vector<std::string>& cells, std::size_t i) {{ return std::strtod(cells[i].c_str(), nullptr); }}
[[maybe_unused]] bool boolean(const std::vector<std::string>& cells, std::size_t i) {{ return cells[i] == "true" || cells[i] == "1"; }}
const char* const kActions[] = {{{names}}};
}}  // namespace

int main() {{
    std::ios::sync_with_stdio(false);
    std::cin.tie(nullptr);
    std::string line;
    if (!std::getline(std::cin, line)) {{ std::cerr << "no header row\\n"; return 2; }}
    std::vector<std::string> head, cells;
    split(line, head);
    const char* const wanted[] = {{{wanted}}};
    std::vector<std::size_t> col;
    for (const char* w : wanted) {{
        std::size_t found = head.size();
        for (std::size_t i = 0; i < head.size(); ++i) {{
            std::string name = head[i].substr(0, head[i].find('['));
            if (name == w) found = i;
        }}
        if (found == head.size()) {{ std::cerr << "missing column " << w << "\\n"; return 2; }}
        col.push_back(found);
    }}
    const std::size_t n_actions = sizeof(kActions) / sizeof(kActions[0]);
    for (long row = 2; std::getline(std::cin, line); ++row) {{
        if (line.empty() || line == "\\r") continue;
        split(line, cells);
        if (cells.size() < head.size()) {{ std::cerr << "row " << row << ": too few fields\\n"; return 1; }}
        std::size_t start = n_actions;
        for (std::size_t a = 0; a < n_actions; ++a)
            if (cells[col[0]] == kActions[a]) start = a;
        if (start == n_actions) {{ std::cerr << "row " << row << ": unknown action " << cells[col[0]] << "\\n"; return 1; }}
        {ns}::Inputs in{{}};
{body}
        std::cout << kActions[static_cast<int>({ns}::decide(in, static_cast<{ns}::Action>(start)))] << '\\n';
    }}
    return 0;
}}
#endif  // LDIPS_POLICY_MAIN"""
