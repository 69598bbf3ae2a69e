// The operator page (components/bridge/web/operator.html), embedded at build time.
#pragma once

#include <string_view>

namespace magpie::bridge {
std::string_view OperatorPage();
}  // namespace magpie::bridge
