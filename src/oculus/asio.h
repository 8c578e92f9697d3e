#pragma once
// Boost.Asio for liboculus sources only (never in public headers). Boost 1.74's
// awaitable.hpp uses std::exchange without including <utility>, which breaks under C++20
// depending on include order, so include it first here.
// clang-format off
#include <utility>
#include <boost/asio.hpp>
// clang-format on
