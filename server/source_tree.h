#pragma once

#include <filesystem>

namespace ltnav::server {

// The source checkout this binary was built from: the last place `ltnav serve`
// looks for web/ and the shipped worlds when it runs from its build tree
// rather than from an installed prefix. Only source_tree.cc sees the path, so
// the other files compile the same in every checkout (and share a compiler
// cache between checkouts).
std::filesystem::path SourceTreeDir();

}  // namespace ltnav::server
