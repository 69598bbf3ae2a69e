// Component plugins: one shared object per component class, with one extern "C" descriptor.
// Put exactly this at the bottom of the component's plugin.cpp:
//
//   MAGPIE_REGISTER_COMPONENT(magpie::ObjectTrackingComponent)
//
// The container loads the .so with dlopen(RTLD_NOW | RTLD_LOCAL | RTLD_NODELETE) (plugins are
// never unloaded: the participant may still hold their types), checks the ABI version and asks
// the descriptor for instances.
#pragma once

#include <cstdint>
#include <string>

#include "magpie/runtime/component.hpp"

namespace magpie::runtime {

// Bump when Component's layout or the descriptor changes: old plugins are then refused.
constexpr uint32_t kComponentAbiVersion = 1;
constexpr const char* kDescriptorSymbol = "magpie_component_descriptor";

struct ComponentDescriptor {
  uint32_t abi_version;
  const char* class_name;
  Component* (*create)();
  void (*destroy)(Component*);
};

// Loads `path` and returns its descriptor, or nullptr with `error` naming the file and what is
// wrong (missing file, not a shared object, no descriptor, ABI mismatch).
const ComponentDescriptor* LoadComponentPlugin(const std::string& path, std::string* error);

}  // namespace magpie::runtime

#define MAGPIE_REGISTER_COMPONENT(Class)                                                      \
  extern "C" __attribute__((visibility("default"))) const ::magpie::runtime::ComponentDescriptor* \
  magpie_component_descriptor() {                                                               \
    static const ::magpie::runtime::ComponentDescriptor descriptor{                            \
        ::magpie::runtime::kComponentAbiVersion, #Class,                                       \
        []() -> ::magpie::runtime::Component* { return new Class(); },                         \
        [](::magpie::runtime::Component* c) { delete c; }};                                    \
    return &descriptor;                                                                         \
  }
