// SPDX-License-Identifier: Apache-2.0
// fmt's implementation, compiled once for the whole project.
//
// Debian ships fmt as headers plus a shared libfmt.so.9. libglovekit links fmt statically, so
// that it carries no run-time dependency on one distribution's libfmt (the Unity and Python
// packages ship the .so alone); this file is that static copy. Every other file includes
// <fmt/format.h> in fmt's default mode, which only declares these functions. In header-only
// mode (FMT_HEADER_ONLY) each of the 50-odd files that format text compiled all of fmt again:
// that made a typical file 2.5 times slower to build (capi/library.cpp: 6.6 s against 2.9 s).
#include <fmt/format-inl.h>

FMT_BEGIN_NAMESPACE
namespace detail {

// The templates that fmt/format.h declares for char and leaves to its library to instantiate.
template auto dragonbox::to_decimal(float x) noexcept -> dragonbox::decimal_fp<float>;
template auto dragonbox::to_decimal(double x) noexcept -> dragonbox::decimal_fp<double>;
template locale_ref::locale_ref(const std::locale &loc);
template auto locale_ref::get<std::locale>() const -> std::locale;
template auto thousands_sep_impl(locale_ref) -> thousands_sep_result<char>;
template auto decimal_point_impl(locale_ref) -> char;
template void buffer<char>::append(const char *, const char *);
template void vformat_to(buffer<char> &, string_view, basic_format_args<FMT_BUFFER_CONTEXT(char)>,
                         locale_ref);

}  // namespace detail
FMT_END_NAMESPACE
