// SPDX-License-Identifier: Apache-2.0
// Windows builds only: the system's text for a GetLastError() code. libstdc++ 12's
// std::system_category() on mingw formats Win32 codes as unknown errno values, so the backends
// that report Windows errors (transport/serial_win32.cpp, store/atomic_file_win32.cpp) ask
// FormatMessage themselves.
#pragma once

#if !defined(_WIN32)
#error "util/win32_error.hpp is for Windows builds only"
#endif

#include <windows.h>

#include <string>

namespace gk::util {

/// "Access is denied. (5)": the message without its trailing line break, and the code itself,
/// which is what a search or a support request needs.
inline std::string win32_error_text(DWORD code) {
  char *text = nullptr;
  const DWORD n = ::FormatMessageA(
      FORMAT_MESSAGE_ALLOCATE_BUFFER | FORMAT_MESSAGE_FROM_SYSTEM | FORMAT_MESSAGE_IGNORE_INSERTS,
      nullptr, code, MAKELANGID(LANG_ENGLISH, SUBLANG_ENGLISH_US), reinterpret_cast<char *>(&text),
      0, nullptr);
  std::string message;
  if (n != 0 && text != nullptr) {
    message.assign(text, n);
    while (!message.empty() && (message.back() == '\n' || message.back() == '\r' ||
                                message.back() == ' ' || message.back() == '.')) {
      message.pop_back();
    }
  }
  if (text != nullptr) ::LocalFree(text);
  if (message.empty()) message = "Windows error";
  return message + " (" + std::to_string(code) + ")";
}

}  // namespace gk::util
