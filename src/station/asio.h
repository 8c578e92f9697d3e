#pragma once
// Boost.Asio / Beast for libstation sources only (never in public headers). Boost 1.74's
// awaitable.hpp needs <utility> first under C++20 (see src/oculus/asio.h).
// clang-format off
#include <utility>
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
// clang-format on
