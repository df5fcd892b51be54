#pragma once
// The one way project code includes Boost.Asio (STYLE.md "facts already checked"):
//  - Boost 1.74's asio/awaitable.hpp uses std::exchange without including <utility>, which g++ 12
//    no longer pulls in transitively;
//  - clang-14 implements C++20 coroutines but Boost 1.74 only detects them for g++, so the two
//    feature macros are set here, identically for every translation unit (they change types).
#include <utility>

#if defined(__clang__) && __cplusplus >= 202002L && !defined(BOOST_ASIO_HAS_CO_AWAIT)
#define BOOST_ASIO_HAS_CO_AWAIT 1
#define BOOST_ASIO_HAS_STD_COROUTINE 1
#endif

#include <boost/asio.hpp>

namespace gaitd::daemon {
namespace asio = boost::asio;
}  // namespace gaitd::daemon
