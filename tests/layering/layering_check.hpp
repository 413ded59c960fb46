#pragma once
// The module rules of docs/ARCHITECTURE.md, checked over a source tree: the table between its layering markers says
// which modules each module may include; every #include of the tree is held against it.

#include <filesystem>
#include <map>
#include <set>
#include <string>
#include <vector>

namespace facsmap::layering {

struct Module {
    std::string name;
    std::string folder;           ///< relative to the tree's root, e.g. "solver/core"
    std::set<std::string> mayUse; ///< direct includes allowed besides the module itself
    bool mayUseAny = false;       ///< "*": any module
};

/// The table of modules read from a markdown file (rows between `<!-- layering:begin -->` and `<!-- layering:end -->`).
/// Throws std::runtime_error naming the file when the markers or rows are malformed, a row names an unknown module, or
/// the allowed edges form a cycle.
std::map<std::string, Module> readModuleTable(const std::filesystem::path& markdown);

/// Every rule broken in the tree under `root`, one line each ("file:line: what"); empty when the tree keeps them.
/// `moduleParents` are the folders whose subfolders must all be modules of the table (solver, engine).
std::vector<std::string> checkTree(const std::filesystem::path& root, const std::map<std::string, Module>& modules,
                                   const std::vector<std::string>& moduleParents);

} // namespace facsmap::layering
