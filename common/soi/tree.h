// The Sea of Images multiresolution tree (docs/algorithms.md section 8): the viewpoints'
// Delaunay triangulation is simplified by half-edge collapses, shortest edge (or lowest residual
// energy) first. Collapsing (u, v) makes a parent at u's viewpoint holding u's image, with
// children u and v; v's site leaves the triangulation. N distinct viewpoints give 2N - 1 nodes.
// Coding roles: the highest node holding an image (its "owner") codes it; an image is an I-frame
// when a P-frame predicts from one of its nodes, which sit at depths 0, L, 2L, ...
#pragma once

#include <functional>
#include <vector>

#include "core/result.h"

namespace pw::soi {

enum class Priority { kLength, kEnergy };
enum class FrameKind : uint8_t {
  kReference = 0,  // holds the same image as its parent (no data of its own)
  kIntra = 1,      // coded on its own
  kPredicted = 2,  // residual from its reference node's image warped to this viewpoint
};

struct TreeNode {
  int parent = -1;
  int child[2] = {-1, -1};  // child[0] holds the same image as this node (u), child[1] is v
  int view = 0;             // index into the viewpoints given to BuildTree: the image it holds
  int depth = 0;            // root 0
  FrameKind kind = FrameKind::kReference;
  int reference = -1;  // kPredicted: the ancestor whose image predicts this one
  bool leaf() const { return child[0] < 0; }
};

struct Tree {
  std::vector<TreeNode> nodes;  // leaves first (one per distinct viewpoint), then parents
  int root = -1;
  std::vector<int> distinct;      // views that got a leaf (the first of each duplicate group)
  std::vector<int> duplicate_of;  // per input view: the view whose leaf stands for it
  int levels = 5;                 // L
};

struct TreeOptions {
  Priority priority = Priority::kLength;
  int levels = 5;  // I-frame spacing L in depth
  // kEnergy: the residual energy of predicting view b from view a (lower collapses first).
  std::function<double(int a, int b)> energy;
  // Viewpoints closer than this (metres) are one viewpoint.
  double duplicate_distance = 1e-9;
};

struct Point2 {
  double x = 0, y = 0;
};

// Builds the tree over 2-D viewpoints; fails on no viewpoints, a non-finite one, or levels < 1.
core::Result<Tree> BuildTree(const std::vector<Point2>& viewpoints, const TreeOptions& options);

// Depths and frame kinds from the shape (BuildTree calls it; also after reading a tree).
void AssignFrames(Tree& tree, int levels);

// Checks the structure (one root, parent/child links, 2N - 1 nodes, u-child holds the parent's
// image, references are I-frame ancestors); the message names the first bad node.
core::Status CheckTree(const Tree& tree);

}  // namespace pw::soi
