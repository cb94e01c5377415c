// Compiling an MJCF string in memory for the envs tests (MuJoCo's virtual file system, no files
// on disk), owned by a unique_ptr. A model that does not compile fails the test with MuJoCo's
// message.
#pragma once

#include <mujoco/mujoco.h>

#include <catch2/catch.hpp>
#include <cstring>
#include <memory>
#include <string>

namespace constellation::test {

struct ModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
using ModelPtr = std::unique_ptr<mjModel, ModelDeleter>;

inline ModelPtr compile_mjcf(const std::string& xml) {
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  mj_makeEmptyFileVFS(vfs.get(), "t.xml", static_cast<int>(xml.size()));
  std::memcpy(vfs->filedata[mj_findFileVFS(vfs.get(), "t.xml")], xml.data(), xml.size());
  char error[1000] = "";
  mjModel* m = mj_loadXML("t.xml", vfs.get(), error, sizeof error);
  mj_deleteVFS(vfs.get());
  INFO(error);
  REQUIRE(m != nullptr);
  return ModelPtr(m);
}

}  // namespace constellation::test
