#pragma once
/// @file node_type.hpp
/// The state of one LBM lattice node (paper Sec. II C, Fig. 1).
#include <cstdint>

namespace lbmlsm::fluid {

/// What occupies a lattice node.
///  - FLUID: carries a distribution f_i and is updated every step.
///  - SOLID: inside the elastic material; fluid links towards it are bounced back (Eq. 12).
///  - INACTIVE: vacuum outside the shell. It holds no fluid and costs no work. A fluid link
///    towards an INACTIVE node is bounced back exactly like a link towards a SOLID node (with the
///    link's wall velocity): vacuum cannot receive fluid, and in the shell scenes such links do
///    not occur because the solid layer between the enclosed fluid and the vacuum is thick.
enum class NodeType : std::uint8_t { FLUID = 0, SOLID = 1, INACTIVE = 2 };

/// Short lower-case name, for messages ("fluid", "solid", "inactive").
const char* to_string(NodeType type);

}  // namespace lbmlsm::fluid
