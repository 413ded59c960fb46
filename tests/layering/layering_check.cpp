#include "layering_check.hpp"

#include <algorithm>
#include <fstream>
#include <functional>
#include <regex>
#include <sstream>
#include <stdexcept>

namespace facsmap::layering {
namespace fs = std::filesystem;

namespace {

std::string trim(const std::string& s) {
    const auto b = s.find_first_not_of(" \t`");
    if (b == std::string::npos) return "";
    const auto e = s.find_last_not_of(" \t`");
    return s.substr(b, e - b + 1);
}

std::vector<std::string> split(const std::string& s, char by) {
    std::vector<std::string> out;
    std::stringstream in(s);
    std::string part;
    while (std::getline(in, part, by)) out.push_back(trim(part));
    return out;
}

// The module whose folder holds `relative` (the longest matching folder), or "" for files outside every module.
std::string moduleOf(const std::string& relative, const std::map<std::string, Module>& modules) {
    std::string best;
    std::size_t bestLength = 0;
    for (const auto& [name, m] : modules) {
        const std::string prefix = m.folder + "/";
        if (relative.compare(0, prefix.size(), prefix) == 0 && prefix.size() > bestLength) {
            best = name;
            bestLength = prefix.size();
        }
    }
    return best;
}

bool isSource(const fs::path& p) {
    const std::string e = p.extension().string();
    // GLSL too: the shaders include the rig's interface header, an edge the table must allow like any other.
    return e == ".cpp" || e == ".hpp" || e == ".h" || e == ".glsl" || e == ".comp" || e == ".vert" || e == ".frag";
}

struct Include {
    std::size_t line;
    std::string target;
    bool quoted;
};

std::vector<Include> includesOf(const fs::path& file) {
    static const std::regex include(R"(^\s*#\s*include\s*([<"])([^">]+)[">])");
    std::vector<Include> out;
    std::ifstream in(file);
    std::string text;
    std::size_t line = 0;
    while (std::getline(in, text)) {
        ++line;
        std::smatch m;
        if (std::regex_search(text, m, include)) out.push_back({line, m[2].str(), m[1].str() == "\""});
    }
    return out;
}

// A concept: a header and its source file (module + stem).
std::string conceptOf(const std::string& module, const fs::path& file) { return module + ":" + file.stem().string(); }

} // namespace

std::map<std::string, Module> readModuleTable(const fs::path& markdown) {
    std::ifstream in(markdown);
    if (!in) throw std::runtime_error(markdown.string() + ": cannot be read");
    std::map<std::string, Module> modules;
    std::vector<std::vector<std::string>> rows;
    std::string line;
    bool inside = false, seenEnd = false;
    while (std::getline(in, line)) {
        if (line.find("<!-- layering:begin -->") != std::string::npos) {
            inside = true;
            continue;
        }
        if (line.find("<!-- layering:end -->") != std::string::npos) {
            seenEnd = inside;
            break;
        }
        if (!inside || line.rfind("|", 0) != 0) continue;
        std::vector<std::string> cells = split(line.substr(1, line.size() - (line.back() == '|' ? 2 : 1)), '|');
        if (cells.size() != 4) throw std::runtime_error(markdown.string() + ": a layering row needs 4 cells: " + line);
        if (cells[0] == "module" || cells[0].find("---") != std::string::npos) continue;
        rows.push_back(cells);
    }
    if (!seenEnd) throw std::runtime_error(markdown.string() + ": no layering:begin / layering:end markers");
    for (const auto& cells : rows) {
        Module m;
        m.name = cells[0];
        m.folder = cells[1];
        for (const std::string& use : split(cells[3], ',')) {
            if (use == "*")
                m.mayUseAny = true;
            else if (!use.empty())
                m.mayUse.insert(use);
        }
        modules[m.name] = m;
    }
    for (const auto& [name, m] : modules) {
        for (const std::string& use : m.mayUse) {
            if (!modules.count(use))
                throw std::runtime_error(markdown.string() + ": module " + name + " may use '" + use +
                                         "', which is no module of the table");
        }
    }
    // The allowed edges must be a DAG, or "does not know" means nothing.
    std::map<std::string, int> state;
    std::function<void(const std::string&, std::vector<std::string>&)> visit = [&](const std::string& n,
                                                                                   std::vector<std::string>& path) {
        state[n] = 1;
        path.push_back(n);
        for (const std::string& use : modules.at(n).mayUse) {
            if (state[use] == 1) {
                std::string cycle;
                for (const std::string& p : path) cycle += p + " -> ";
                throw std::runtime_error(markdown.string() + ": the allowed edges form a cycle: " + cycle + use);
            }
            if (state[use] == 0) visit(use, path);
        }
        path.pop_back();
        state[n] = 2;
    };
    for (const auto& [name, m] : modules) {
        std::vector<std::string> path;
        if (state[name] == 0) visit(name, path);
    }
    return modules;
}

std::vector<std::string> checkTree(const fs::path& root, const std::map<std::string, Module>& modules,
                                   const std::vector<std::string>& moduleParents) {
    std::vector<std::string> problems;
    for (const std::string& parent : moduleParents) {
        if (!fs::is_directory(root / parent)) continue;
        for (const auto& entry : fs::directory_iterator(root / parent)) {
            if (!entry.is_directory()) continue;
            const std::string folder = parent + "/" + entry.path().filename().string();
            const bool listed =
                std::any_of(modules.begin(), modules.end(), [&](const auto& m) { return m.second.folder == folder; });
            if (!listed)
                problems.push_back(folder + ": a folder of " + parent + "/ that the module table does not list");
        }
    }
    // Concept graph: an edge for each include between concepts of the tree. Header-only concepts (no source file)
    // are contracted into their includers, so a module's private implementation header does not count as a cycle.
    std::map<std::string, std::set<std::string>> edges;
    std::set<std::string> withSource;
    std::map<std::string, std::string> where; // concept -> a file of it, for messages
    for (const auto& [name, m] : modules) {
        if (!fs::is_directory(root / m.folder)) continue;
        for (const auto& entry : fs::recursive_directory_iterator(root / m.folder)) {
            if (!entry.is_regular_file() || !isSource(entry.path())) continue;
            const std::string relative = fs::relative(entry.path(), root).generic_string();
            if (moduleOf(relative, modules) != name) continue; // a nested module's file
            const std::string self = conceptOf(name, entry.path());
            where.emplace(self, relative);
            if (entry.path().extension() == ".cpp") withSource.insert(self);
            for (const Include& inc : includesOf(entry.path())) {
                const std::string at = relative + ":" + std::to_string(inc.line) + ": ";
                if (inc.target.find("..") != std::string::npos) {
                    problems.push_back(at + "includes \"" + inc.target + "\" through a parent folder");
                    continue;
                }
                if (inc.target.rfind("facsmap/", 0) == 0) {
                    const std::size_t slash = inc.target.find('/', 8);
                    const std::string used = inc.target.substr(8, slash == std::string::npos ? 0 : slash - 8);
                    if (!modules.count(used)) {
                        problems.push_back(at + "includes " + inc.target + " of '" + used +
                                           "', no module of the table");
                        continue;
                    }
                    if (used == "cli") {
                        problems.push_back(at + "includes the CLI (" + inc.target + "): nothing depends on samples/");
                        continue;
                    }
                    if (used != name && !m.mayUseAny && !m.mayUse.count(used)) {
                        problems.push_back(at + "includes " + inc.target + ": " + name + " may not use " + used +
                                           " (docs/ARCHITECTURE.md)");
                        continue;
                    }
                    const Module& target = modules.at(used);
                    const fs::path header = root / target.folder / "include" / inc.target;
                    if (fs::is_regular_file(header)) edges[self].insert(conceptOf(used, header));
                } else if (inc.quoted) {
                    const fs::path local = entry.path().parent_path() / inc.target;
                    if (!fs::is_regular_file(local)) {
                        problems.push_back(at + "includes \"" + inc.target +
                                           "\", which is not beside it: other modules' files are included as "
                                           "facsmap/<module>/...");
                        continue;
                    }
                    edges[self].insert(conceptOf(name, local));
                }
            }
        }
    }
    // Contract header-only concepts: a concept's edges reach through them to the concepts with a source file.
    std::function<void(const std::string&, std::set<std::string>&, std::set<std::string>&)> through =
        [&](const std::string& c, std::set<std::string>& seen, std::set<std::string>& out) {
            for (const std::string& t : edges[c]) {
                if (withSource.count(t))
                    out.insert(t);
                else if (seen.insert(t).second)
                    through(t, seen, out);
            }
        };
    std::map<std::string, std::set<std::string>> graph;
    for (const std::string& c : withSource) {
        std::set<std::string> seen{c};
        through(c, seen, graph[c]);
        graph[c].erase(c);
    }
    std::map<std::string, int> state;
    std::vector<std::string> path;
    std::function<void(const std::string&)> visit = [&](const std::string& n) {
        state[n] = 1;
        path.push_back(n);
        for (const std::string& t : graph[n]) {
            if (state[t] == 1) {
                std::string cycle;
                for (auto it = std::find(path.begin(), path.end(), t); it != path.end(); ++it) cycle += *it + " -> ";
                problems.push_back(where[t] + ": include cycle between concepts: " + cycle + t);
            } else if (state[t] == 0) {
                visit(t);
            }
        }
        path.pop_back();
        state[n] = 2;
    };
    for (const std::string& c : withSource) {
        if (state[c] == 0) visit(c);
    }
    return problems;
}

} // namespace facsmap::layering
