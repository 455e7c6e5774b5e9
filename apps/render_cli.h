// The `discsim render` subcommand (CLI11 kept out of render.h, STYLE.md).
#pragma once

namespace CLI {
class App;
}

namespace disc {

// Adds `render` to `app`. Its callback runs RunRender (apps/render.h) and prints a one-line
// summary; disc::Error propagates out of the callback (that is, out of app.parse()) to the
// caller's top-level catch. Returns the subcommand so the caller can test ->parsed().
CLI::App* AddRenderCommand(CLI::App& app);

}  // namespace disc
