// The module layout's include rules (docs/architecture.md), as tools/check-layout.sh enforces
// them on every build: the real tree passes, and a planted violation of each rule fails with
// the file, the line and the rule named.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "support/tool_run.h"

namespace {

using triage::test::run;
using triage::test::RunResult;
using triage::test::TempDir;

// A source tree with the layout's folders and one file holding `text` at `rel`.
RunResult check_tree(const TempDir& dir, const std::string& rel, const std::string& text) {
  for (const char* d : {"engine/core/src", "engine/gpu/src", "content/src", "tools/eval"})
    std::filesystem::create_directories(dir.path / d);
  std::filesystem::create_directories((dir.path / rel).parent_path());
  std::ofstream(dir.path / rel) << text;
  return run("check-layout.sh " + dir.path.string());
}

TEST(Layout, TheSourceTreeFollowsItsRules) {
  const RunResult r = run(std::string("check-layout.sh ") + TRIAGE_SOURCE_DIR);
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(r.output, "");
}

TEST(Layout, AllowedIncludesPass) {
  TempDir dir;
  check_tree(dir, "engine/core/src/a.cpp", "#include <vector>\n#include \"triage/error.h\"\n");
  check_tree(dir, "engine/gpu/src/b.cpp", "#include \"triage/platform/gl.h\"\n#include <GLES3/gl3.h>\n");
  const RunResult r = check_tree(dir, "content/src/c.cpp",
                                 "#include \"triage/platform/file.h\"\n#include \"triage/mesh.h\"\n");
  EXPECT_EQ(r.status, 0) << r.output;
}

struct Violation {
  const char* file;
  const char* text;
  int line;  // of the violating include
  const char* rule;
};

TEST(Layout, EachRuleFailsOnAPlantedViolation) {
  const Violation cases[] = {
      {"engine/core/src/a.cpp", "#include <vector>\n#include <GLES3/gl3.h>\n", 2,
       "the engine core includes no GL or EGL header"},
      {"engine/core/include/x.h", "  #  include <EGL/egl.h>\n", 1,
       "the engine core includes no GL or EGL header"},
      {"engine/core/src/a.cpp", "#include \"triage/platform/file.h\"\n", 1,
       "the engine core makes no OS or GL call"},
      {"engine/core/src/a.cpp", "#include \"triage/gpu/scene_gpu.h\"\n", 1,
       "does not depend on the engine's GPU side"},
      {"engine/gpu/src/b.cpp", "#include \"triage/content/mip.h\"\n", 1,
       "engine/ includes nothing from content/"},
      {"engine/core/src/a.cpp", "#include \"triage/content/radiosity.h\"\n", 1,
       "engine/ includes nothing from content/"},
      {"engine/gpu/src/b.cpp", "#include \"eval/compare.h\"\n", 1, "engine/ includes nothing from tools/"},
      {"content/src/c.cpp", "#include <GLES3/gl3.h>\n", 1, "content/ includes no GL or EGL header"},
      {"content/src/c.cpp", "#include \"triage/platform/egl_context.h\"\n", 1,
       "content/ does not depend on GL"},
      {"content/src/c.cpp", "#include \"../../tools/cli.h\"\n", 1, "content/ includes nothing from tools/"},
      {"platform/src/gl.cpp", "#include \"triage/pack_format.h\"\n", 1,
       "the platform layer knows GL and the OS, not the pack format"},
      {"tools/cook/main.cpp", "#include \"../cli.h\"\n#include <EGL/egl.h>\n", 2,
       "triage-cook includes no GL or EGL header"},
      {"tools/cook/main.cpp", "#include \"eval/mesh_compare.h\"\n", 1,
       "triage-cook does not depend on GL, the evaluation"},
      {"tools/cook/main.cpp", "#include \"triage/platform/egl_context.h\"\n", 1,
       "triage-cook does not depend on GL"},
      {"tools/eval/x.cpp", "#include \"triage/gpu/residency.h\"\n", 1,
       "a program builds the frame through gpu::Runtime"},
      {"examples/game/main.cpp", "#include <vector>\n#include \"triage/gpu/scene_gpu.h\"\n", 2,
       "a program builds the frame through gpu::Runtime"},
      {"tools/run/main.cpp",
       "#include \"triage/gpu/runtime.h\"\nint f() {\n  triage::gpu::ResidencyController rc;\n}\n", 3,
       "the frame's parts are the runtime's"},
      {"engine/gpu/src/renderer.cpp", "struct Impl {\n  gpu::SceneGpu scene;\n};\n", 2,
       "the frame's parts are the runtime's"},
      {"examples/game/main.cpp", "  PredictionCamera predictor(o);\n", 1,
       "the frame's parts are the runtime's"},
  };
  for (const Violation& v : cases) {
    TempDir dir;
    const RunResult r = check_tree(dir, v.file, v.text);
    EXPECT_EQ(r.status, 1) << v.file << ": " << v.text << r.output;
    const std::string where = std::string(v.file) + ":" + std::to_string(v.line) + ":";
    EXPECT_NE(r.output.find(where), std::string::npos) << where << "\n" << r.output;
    EXPECT_NE(r.output.find(v.rule), std::string::npos) << r.output;
  }
}

// What docs/cooking.md promises of the cook's steps (hermetic, for remote execution): the
// built triage-cook loads no EGL or GLES library, and the CLI's --criterion auto renders in
// triage-run, another process (RunCli.MeshCompareWritesEveryViewAndTheCookPicksByIt).
TEST(Layout, TheCookLinksNoGlLibrary) {
  const triage::test::RunResult r =
      triage::test::run_command("ldd " + std::string(TRIAGE_PROGRAM_DIR) + "/triage-cook");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("libzstd"), std::string::npos) << "ldd lists the cook's libraries\n" << r.output;
  for (const char* lib : {"libEGL", "libGLES", "libGL.", "libgbm", "libSDL2"})
    EXPECT_EQ(r.output.find(lib), std::string::npos) << lib << "\n" << r.output;
  // triage-run, which renders, does load them: the check sees a GL library where there is one.
  const triage::test::RunResult run =
      triage::test::run_command("ldd " + std::string(TRIAGE_PROGRAM_DIR) + "/triage-run");
  ASSERT_EQ(run.status, 0) << run.output;
  EXPECT_NE(run.output.find("libEGL"), std::string::npos) << run.output;
}

}  // namespace
