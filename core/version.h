// The build's version, for --version and every output's provenance.
#pragma once

namespace disc {

// "0.1.0 (git v0.1.0-12-gabc1234-dirty)": the project version and `git describe` of the
// checkout at build time ("git unknown" outside a git checkout).
const char* Version();
// The project version alone ("0.1.0") and the `git describe` text alone.
const char* ProjectVersion();
const char* GitDescribe();

}  // namespace disc
