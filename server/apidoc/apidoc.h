// The API's OpenAPI 3.1 document (protocol/openapi.yaml), compiled into the server so that an
// installed server serves it without a source tree. Depends on: nothing.
#pragma once
#include <string_view>

namespace ivie::apidoc {

// protocol/openapi.yaml as it was when the server was built.
std::string_view openapi_yaml();

}  // namespace ivie::apidoc
