#include "magpie/runtime/plugin.hpp"

#include <dlfcn.h>

#include <filesystem>

namespace magpie::runtime {

const ComponentDescriptor* LoadComponentPlugin(const std::string& path, std::string* error) {
  auto fail = [&](const std::string& m) -> const ComponentDescriptor* {
    if (error) *error = path + ": " + m;
    return nullptr;
  };
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return fail("plugin file not found");
  // Never unloaded (RTLD_NODELETE): the participant may hold the plugin's type supports until it
  // is deleted, and unloading their code first crashes at shutdown.
  void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL | RTLD_NODELETE);
  if (handle == nullptr) {
    const char* e = dlerror();
    return fail(std::string("cannot load: ") + (e ? e : "unknown dlopen error"));
  }
  using DescriptorFn = const ComponentDescriptor* (*)();
  auto fn = reinterpret_cast<DescriptorFn>(dlsym(handle, kDescriptorSymbol));
  if (fn == nullptr) {
    return fail(std::string("expected a magpie component plugin exporting ") + kDescriptorSymbol +
                "() (MAGPIE_REGISTER_COMPONENT), found none");
  }
  const ComponentDescriptor* d = fn();
  if (d == nullptr || d->create == nullptr || d->destroy == nullptr) {
    return fail("descriptor is incomplete");
  }
  if (d->abi_version != kComponentAbiVersion) {
    return fail("expected component ABI version " + std::to_string(kComponentAbiVersion) +
                ", got " + std::to_string(d->abi_version) + " (rebuild the plugin)");
  }
  return d;
}

}  // namespace magpie::runtime
