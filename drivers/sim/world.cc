#include "drivers/sim/world.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <utility>

#include "drivers/sim/internal/validate.h"
#include "drivers/sim/internal/world_fields.h"
#include "drivers/sim/polygon.h"
#include "drivers/sim/random.h"
#include "engine/common/angles.h"

namespace ltnav::drivers::sim {
namespace {

using engine::FormatNumber;

using engine::Error;
using engine::InvalidArgument;
using engine::Result;
using internal::Fields;
using internal::kMaxPointsPerGenerator;
using internal::Rule;
using nlohmann::json;

constexpr int kWorldVersion = 1;
// Points on an occluding surface sit this far in front of it, so the
// surface does not hide its own texture.
constexpr double kSurfaceOffsetM = 1e-3;
constexpr double kMaxTeachSpeedMps = 0.75;  // a Pioneer-3DX's top speed
// A wall generator describes its textured face; the solid wall is a slab of
// this thickness behind it (on the side the texture does not face), the
// thickness of the interior walls the worlds draw as obstacles.
constexpr double kWallThicknessM = 0.1;

Eigen::Vector2d RadialNormal(const Eigen::Vector2d& from_centre) {
  const double n = from_centre.norm();
  return n > 0.0 ? Eigen::Vector2d(from_centre / n) : Eigen::Vector2d::Zero();
}

// What every generator shares: the point size, the stability range, and
// the stream its positions and descriptors are drawn from.
struct Generator {
  LandmarkKind kind;
  double size_m;
  double stability_min;
  Random random;
  World* world;
  int32_t moving_object = -1;
  int32_t generator = -1;

  void Add(const Eigen::Vector3d& position_m, const Eigen::Vector2d& normal) {
    Add(position_m, normal, size_m);
  }
  void Add(const Eigen::Vector3d& position_m, const Eigen::Vector2d& normal,
           double size) {
    WorldLandmark l;
    l.id = static_cast<int32_t>(world->landmarks.size());
    l.kind = kind;
    l.position_m = position_m;
    l.normal = normal;
    l.size_m = size;
    l.stability = random.Uniform(stability_min, 1.0);
    l.moving_object = moving_object;
    l.generator = generator;
    l.descriptor = RandomDescriptor(random);
    world->landmarks.push_back(l);
  }
};

// Points on a vertical rectangle from `a` to `b` (ground plan), z in
// [z_min, z_max], facing `normal`.
void AddSurface(Generator& g, const Eigen::Vector2d& a,
                const Eigen::Vector2d& b, double z_min, double z_max,
                int64_t count, const Eigen::Vector2d& normal, double offset_m) {
  for (int64_t i = 0; i < count; ++i) {
    const Eigen::Vector2d p =
        a + g.random.Uniform() * (b - a) + offset_m * normal;
    g.Add(Eigen::Vector3d(p.x(), p.y(), g.random.Uniform(z_min, z_max)),
          normal);
  }
}

// The number of points of density `density` over `area`; an error past the
// limit.
int64_t PointCount(Fields& f, double density, double area_m2) {
  const double n = std::round(density * area_m2);
  if (n > static_cast<double>(kMaxPointsPerGenerator)) {
    f.Fail("density_per_m2 " + FormatNumber(density) + " over " +
               FormatNumber(area_m2) + " m^2 gives " + FormatNumber(n) +
               " points, more than the limit " +
               std::to_string(kMaxPointsPerGenerator),
           f.Ptr("density_per_m2"));
    return 0;
  }
  return static_cast<int64_t>(n);
}

Obstacle MakeObstacle(std::vector<Eigen::Vector2d> footprint, double height_m) {
  Obstacle o;
  o.footprint_m = std::move(footprint);
  o.height_m = height_m;
  o.min_m = o.footprint_m[0];
  o.max_m = o.footprint_m[0];
  for (const Eigen::Vector2d& p : o.footprint_m) {
    o.min_m = o.min_m.cwiseMin(p);
    o.max_m = o.max_m.cwiseMax(p);
  }
  return o;
}

Solid MakeSolid(std::vector<Eigen::Vector2d> footprint, double bottom_m,
                double top_m) {
  Solid s;
  s.footprint_m = std::move(footprint);
  s.bottom_m = bottom_m;
  s.top_m = top_m;
  s.min_m = s.footprint_m[0];
  s.max_m = s.footprint_m[0];
  for (const Eigen::Vector2d& p : s.footprint_m) {
    s.min_m = s.min_m.cwiseMin(p);
    s.max_m = s.max_m.cwiseMax(p);
  }
  return s;
}

Solid MakeDisc(const Eigen::Vector2d& centre, double radius_m, double bottom_m,
               double top_m) {
  Solid s;
  s.centre_m = centre;
  s.radius_m = radius_m;
  s.bottom_m = bottom_m;
  s.top_m = top_m;
  s.min_m = centre - Eigen::Vector2d::Constant(radius_m);
  s.max_m = centre + Eigen::Vector2d::Constant(radius_m);
  return s;
}

std::vector<Eigen::Vector2d> Footprint(Fields& f, const std::string& key) {
  std::vector<Eigen::Vector2d> polygon = f.Polyline(key, 3);
  if (f.ok() && !(std::abs(SignedArea(polygon)) > 0.0)) {
    f.Fail(key + " must enclose an area, got a degenerate polygon", f.Ptr(key));
  }
  return polygon;
}

void ParsePoints(Fields& f, Generator& g) {
  const json* points = f.Array("points", true, 1);
  if (points == nullptr) return;
  for (size_t i = 0; i < points->size() && f.ok(); ++i) {
    std::optional<Error> error;
    Fields p((*points)[i], f.Ptr("points") + "/" + std::to_string(i), error);
    const Eigen::Vector3d position = p.Vec3("position_m");
    const json* normal_deg = p.Get("normal_deg", false);
    Eigen::Vector2d normal = Eigen::Vector2d::Zero();
    if (normal_deg != nullptr) {
      const double a = engine::DegToRad(p.Number("normal_deg", 0.0));
      normal = Eigen::Vector2d(std::cos(a), std::sin(a));
    }
    const double size_m = p.Number("size_m", g.size_m, Rule::kPositive);
    p.Finish();
    if (error) {
      f.Fail(error->message, error->pointer);
      return;
    }
    g.Add(position, normal, size_m);
  }
}

void ParseWall(Fields& f, Generator& g) {
  const Eigen::Vector2d from = f.Vec2("from_m");
  const Eigen::Vector2d to = f.Vec2("to_m");
  const double z_min = f.Number("z_min_m", 0.0, Rule::kNonNegative);
  const double z_max = f.Number("z_max_m", std::nullopt, Rule::kPositive);
  const double density =
      f.Number("density_per_m2", std::nullopt, Rule::kPositive);
  if (!f.ok()) return;
  const double length = (to - from).norm();
  if (!(length > 0.0))
    return f.Fail("to_m must differ from from_m", f.Ptr("to_m"));
  if (!(z_max > z_min)) {
    return f.Fail("z_max_m must be > z_min_m " + FormatNumber(z_min) +
                      ", got " + FormatNumber(z_max),
                  f.Ptr("z_max_m"));
  }
  const Eigen::Vector2d dir = (to - from) / length;
  const int64_t count = PointCount(f, density, length * (z_max - z_min));
  // The texture faces the left of from→to (counter-clockwise rooms face in).
  const Eigen::Vector2d normal(-dir.y(), dir.x());
  AddSurface(g, from, to, z_min, z_max, count, normal, 0.0);
  // The wall itself stands on the floor behind its face, whatever part of
  // it is textured.
  const Eigen::Vector2d back = -kWallThicknessM * normal;
  g.world->solids.push_back(
      MakeSolid({from, from + back, to + back, to}, 0.0, z_max));
}

void ParseCluster(Fields& f, Generator& g) {
  const Eigen::Vector3d c = f.Vec3("center_m");
  const Eigen::Vector3d h(f.Number("half_x_m", std::nullopt, Rule::kPositive),
                          f.Number("half_y_m", std::nullopt, Rule::kPositive),
                          f.Number("half_z_m", std::nullopt, Rule::kPositive));
  const int64_t count = f.Count("count", std::nullopt);
  const bool occludes = f.Bool("occludes", false);
  if (!f.ok()) return;
  if (!(c.z() - h.z() >= 0.0)) {
    return f.Fail("center_m z " + FormatNumber(c.z()) +
                      " puts the box below the ground (half_z_m " +
                      FormatNumber(h.z()) + ")",
                  f.Ptr("center_m"));
  }
  // Texture on the four sides and the top of a box, by area.
  const double side_x = 2 * h.y() * 2 * h.z();  // faces normal to ±x
  const double side_y = 2 * h.x() * 2 * h.z();
  const double top = 2 * h.x() * 2 * h.y();
  const double total = 2 * side_x + 2 * side_y + top;
  const double offset = occludes ? kSurfaceOffsetM : 0.0;
  for (int64_t i = 0; i < count; ++i) {
    double pick = g.random.Uniform() * total;
    const double u = g.random.Uniform(-1.0, 1.0);
    const double v = g.random.Uniform(-1.0, 1.0);
    Eigen::Vector3d p;
    Eigen::Vector2d n = Eigen::Vector2d::Zero();
    if ((pick -= top) < 0.0) {
      p = c + Eigen::Vector3d(u * h.x(), v * h.y(), h.z() + offset);
    } else if ((pick -= 2 * side_x) < 0.0) {
      n = Eigen::Vector2d(pick < -side_x ? -1.0 : 1.0, 0.0);
      p = c + Eigen::Vector3d(n.x() * (h.x() + offset), u * h.y(), v * h.z());
    } else {
      n = Eigen::Vector2d(0.0, pick - 2 * side_y < -side_y ? -1.0 : 1.0);
      p = c + Eigen::Vector3d(u * h.x(), n.y() * (h.y() + offset), v * h.z());
    }
    g.Add(p, n);
  }
  // The furniture is solid whether or not it occludes.
  const Eigen::Vector2d lo = c.head<2>() - h.head<2>();
  const Eigen::Vector2d hi = c.head<2>() + h.head<2>();
  const std::vector<Eigen::Vector2d> box = {
      lo, {hi.x(), lo.y()}, hi, {lo.x(), hi.y()}};
  g.world->solids.push_back(MakeSolid(box, c.z() - h.z(), c.z() + h.z()));
  if (occludes) g.world->obstacles.push_back(MakeObstacle(box, c.z() + h.z()));
}

void ParseTree(Fields& f, Generator& g) {
  const Eigen::Vector2d at = f.Vec2("position_m");
  const int64_t count = f.Count("count", std::nullopt);
  const double trunk_r = f.Number("trunk_radius_m", 0.2, Rule::kPositive);
  const double trunk_h = f.Number("trunk_height_m", 2.5, Rule::kPositive);
  const double crown_r = f.Number("crown_radius_m", 2.0, Rule::kPositive);
  if (!f.ok()) return;
  // Solid: the trunk, and the crown as the cylinder round its sphere.
  g.world->solids.push_back(MakeDisc(at, trunk_r, 0.0, trunk_h));
  g.world->solids.push_back(
      MakeDisc(at, crown_r, trunk_h, trunk_h + 2.0 * crown_r));
  // A quarter of the texture on the trunk, the rest on the crown's surface.
  const Eigen::Vector3d crown(at.x(), at.y(), trunk_h + crown_r);
  for (int64_t i = 0; i < count; ++i) {
    if (i % 4 == 0) {
      const double a = g.random.Uniform(-engine::kPi, engine::kPi);
      const Eigen::Vector2d n(std::cos(a), std::sin(a));
      const Eigen::Vector2d p = at + trunk_r * n;
      g.Add(Eigen::Vector3d(p.x(), p.y(), g.random.Uniform(0.0, trunk_h)), n);
      continue;
    }
    Eigen::Vector3d d(g.random.Normal(), g.random.Normal(), g.random.Normal());
    if (d.norm() == 0.0) d = Eigen::Vector3d::UnitZ();
    d.normalize();
    g.Add(crown + crown_r * d, RadialNormal(d.head<2>()));
  }
}

void ParseFacade(Fields& f, Generator& g) {
  std::vector<Eigen::Vector2d> footprint = Footprint(f, "footprint_m");
  const double height = f.Number("height_m", std::nullopt, Rule::kPositive);
  const double density =
      f.Number("density_per_m2", std::nullopt, Rule::kPositive);
  const bool occludes = f.Bool("occludes", true);
  if (!f.ok()) return;
  double perimeter = 0.0;
  for (size_t i = 0; i < footprint.size(); ++i) {
    perimeter += (footprint[(i + 1) % footprint.size()] - footprint[i]).norm();
  }
  if (PointCount(f, density, perimeter * height) == 0 && !f.ok()) return;
  // Outward normals: right of each edge for a counter-clockwise footprint.
  const double outward = SignedArea(footprint) > 0.0 ? 1.0 : -1.0;
  for (size_t i = 0; i < footprint.size(); ++i) {
    const Eigen::Vector2d a = footprint[i];
    const Eigen::Vector2d b = footprint[(i + 1) % footprint.size()];
    const Eigen::Vector2d dir = (b - a).normalized();
    const Eigen::Vector2d n = outward * Eigen::Vector2d(dir.y(), -dir.x());
    const int64_t count =
        static_cast<int64_t>(std::round(density * (b - a).norm() * height));
    AddSurface(g, a, b, 0.0, height, count, n,
               occludes ? kSurfaceOffsetM : 0.0);
  }
  // The building is solid whether or not it occludes.
  g.world->solids.push_back(MakeSolid(footprint, 0.0, height));
  if (occludes)
    g.world->obstacles.push_back(MakeObstacle(std::move(footprint), height));
}

void ParseHorizon(Fields& f, Generator& g) {
  const int64_t count = f.Count("count", std::nullopt);
  const Eigen::Vector2d centre = f.Vec2("center_m", Eigen::Vector2d::Zero());
  const double r_min = f.Number("min_distance_m", 100.0, Rule::kPositive);
  const double r_max = f.Number("max_distance_m", 2000.0, Rule::kPositive);
  const double z_min = f.Number("min_height_m", 0.0, Rule::kNonNegative);
  const double z_max = f.Number("max_height_m", 60.0, Rule::kPositive);
  if (!f.ok()) return;
  if (!(r_max >= r_min)) {
    return f.Fail("max_distance_m must be >= min_distance_m " +
                      FormatNumber(r_min) + ", got " + FormatNumber(r_max),
                  f.Ptr("max_distance_m"));
  }
  if (!(z_max >= z_min)) {
    return f.Fail("max_height_m must be >= min_height_m " +
                      FormatNumber(z_min) + ", got " + FormatNumber(z_max),
                  f.Ptr("max_height_m"));
  }
  // Log-uniform distance: as many landmarks per octave of distance.
  for (int64_t i = 0; i < count; ++i) {
    const double a = g.random.Uniform(-engine::kPi, engine::kPi);
    const double r =
        r_min * std::exp(g.random.Uniform() * std::log(r_max / r_min));
    const Eigen::Vector2d n(std::cos(a), std::sin(a));
    const Eigen::Vector2d p = centre + r * n;
    g.Add(Eigen::Vector3d(p.x(), p.y(), g.random.Uniform(z_min, z_max)), -n);
  }
}

void ParseMovingObject(Fields& f, Generator& g) {
  MovingObject m;
  m.path_m = f.Polyline("path_m", 2);
  m.speed_mps = f.Number("speed_mps", std::nullopt, Rule::kPositive);
  m.loop = f.Bool("loop", true);
  m.phase_s = f.Number("phase_s", 0.0, Rule::kNonNegative);
  const double radius = f.Number("radius_m", 0.25, Rule::kPositive);
  const double height = f.Number("height_m", 1.7, Rule::kPositive);
  const int64_t count = f.Count("count", 20);
  if (!f.ok()) return;
  m.radius_m = radius;
  m.height_m = height;
  g.moving_object = static_cast<int32_t>(g.world->moving_objects.size());
  g.world->moving_objects.push_back(std::move(m));
  for (int64_t i = 0; i < count; ++i) {
    const double a = g.random.Uniform(-engine::kPi, engine::kPi);
    const Eigen::Vector2d n(std::cos(a), std::sin(a));
    g.Add(Eigen::Vector3d(radius * n.x(), radius * n.y(),
                          g.random.Uniform(0.1, height)),
          n);
  }
}

struct GeneratorType {
  const char* name;
  LandmarkKind kind;
  double default_size_m;
  void (*parse)(Fields&, Generator&);
};

constexpr GeneratorType kGenerators[] = {
    {"points", LandmarkKind::kPoint, 0.05, ParsePoints},
    {"wall", LandmarkKind::kWall, 0.05, ParseWall},
    {"cluster", LandmarkKind::kCluster, 0.04, ParseCluster},
    {"tree", LandmarkKind::kTree, 0.15, ParseTree},
    {"facade", LandmarkKind::kFacade, 0.3, ParseFacade},
    {"horizon", LandmarkKind::kHorizon, 20.0, ParseHorizon},
};

// Generator streams: landmark generator i draws from stream i, moving
// object j from kMovingStream + j.
constexpr uint64_t kMovingStream = 1u << 20;

void ParseGenerator(const json& item, const std::string& pointer,
                    uint64_t stream, World& world,
                    std::optional<Error>& error) {
  Fields f(item, pointer, error);
  const std::string type = f.String("type", std::nullopt);
  if (!f.ok()) return;
  const GeneratorType* kind = nullptr;
  for (const GeneratorType& t : kGenerators) {
    if (type == t.name) kind = &t;
  }
  if (kind == nullptr) {
    return f.Fail(
        "type must be one of points, wall, cluster, tree, facade, horizon, got "
        "'" +
            type + "'",
        f.Ptr("type"));
  }
  Generator g{kind->kind,
              f.Number("size_m", kind->default_size_m, Rule::kPositive),
              f.Number("stability_min", 0.8, Rule::kUnit),
              Random(world.seed, stream), &world};
  if (!f.ok()) return;
  g.generator = static_cast<int32_t>(stream);
  const size_t obstacles_before = world.obstacles.size();
  const size_t solids_before = world.solids.size();
  kind->parse(f, g);
  for (size_t i = obstacles_before; i < world.obstacles.size(); ++i)
    world.obstacles[i].generator = g.generator;
  for (size_t i = solids_before; i < world.solids.size(); ++i)
    world.solids[i].generator = g.generator;
  f.Finish();
}

void ParseObstacle(const json& item, const std::string& pointer, World& world,
                   std::optional<Error>& error) {
  Fields f(item, pointer, error);
  std::vector<Eigen::Vector2d> footprint = Footprint(f, "footprint_m");
  const double height = f.Number("height_m", std::nullopt, Rule::kPositive);
  f.Finish();
  if (!f.ok()) return;
  world.solids.push_back(MakeSolid(footprint, 0.0, height));
  world.obstacles.push_back(MakeObstacle(std::move(footprint), height));
}

void ParseTeachPath(const json& item, const std::string& pointer, World& world,
                    std::optional<Error>& error) {
  Fields f(item, pointer, error);
  TeachPath path;
  path.name = f.String("name", std::nullopt);
  path.waypoints_m = f.Polyline("waypoints_m", 2);
  path.speed_mps = f.Number("speed_mps", 0.4, Rule::kPositive);
  f.Finish();
  if (!f.ok()) return;
  if (path.speed_mps > kMaxTeachSpeedMps) {
    return f.Fail("speed_mps must be <= " + FormatNumber(kMaxTeachSpeedMps) +
                      ", got " + FormatNumber(path.speed_mps),
                  f.Ptr("speed_mps"));
  }
  for (const TeachPath& other : world.teach_paths) {
    if (other.name == path.name) {
      return f.Fail("name '" + path.name + "' is used by an earlier teach path",
                    f.Ptr("name"));
    }
  }
  world.teach_paths.push_back(std::move(path));
}

template <typename Parse>
void ForEachItem(Fields& top, const std::string& key, bool required,
                 size_t min_items, Parse&& parse) {
  const json* items = top.Array(key, required, min_items);
  if (items == nullptr) return;
  for (size_t i = 0; i < items->size() && top.ok(); ++i) {
    parse((*items)[i], top.Ptr(key) + "/" + std::to_string(i), i);
  }
}

}  // namespace

Eigen::Vector2d MovingObjectPosition(const MovingObject& object, double t_s) {
  const std::vector<Eigen::Vector2d>& p = object.path_m;
  const size_t segments = object.loop ? p.size() : p.size() - 1;
  double length = 0.0;
  for (size_t i = 0; i < segments; ++i)
    length += (p[(i + 1) % p.size()] - p[i]).norm();
  double s = object.speed_mps * (t_s + object.phase_s);
  // Times before 0 walk the timetable backwards (People turns a person
  // back along its path).
  if (object.loop) {
    s = std::fmod(s, length);
    if (s < 0.0) s += length;
  } else {
    s = std::fmod(s, 2.0 * length);
    if (s < 0.0) s += 2.0 * length;
    if (s > length) s = 2.0 * length - s;
  }
  for (size_t i = 0; i < segments; ++i) {
    const Eigen::Vector2d& a = p[i];
    const Eigen::Vector2d& b = p[(i + 1) % p.size()];
    const double l = (b - a).norm();
    if (l == 0.0) continue;  // a loop whose last point is its first
    if (s <= l) return a + (s / l) * (b - a);
    s -= l;
  }
  return p[object.loop ? 0 : p.size() - 1];
}

Result<const TeachPath*> World::FindTeachPath(
    std::string_view path_name) const {
  for (const TeachPath& p : teach_paths) {
    if (path_name.empty() || p.name == path_name) return &p;
  }
  std::string names;
  for (const TeachPath& p : teach_paths)
    names += (names.empty() ? "" : ", ") + p.name;
  return engine::NotFound("teach path '" + std::string(path_name) +
                          "' not found in world " + name + " (has " + names +
                          ")");
}

Result<World> ParseWorld(std::string_view json_text) {
  const json doc = json::parse(json_text.begin(), json_text.end(), nullptr,
                               /*allow_exceptions=*/false);
  if (doc.is_discarded())
    return InvalidArgument("the world is not valid JSON", "");
  std::optional<Error> error;
  World world;
  Fields top(doc, "", error);
  const json* version = top.Get("version", true);
  if (version != nullptr &&
      !(version->is_number_integer() && *version == kWorldVersion)) {
    top.Fail("version must be " + std::to_string(kWorldVersion) + ", got " +
                 version->dump(),
             "/version");
  }
  world.name = top.String("name", std::nullopt);
  world.description = top.String("description", "");
  const json* seed = top.Get("seed", false);
  if (seed != nullptr) {
    if (seed->is_number_unsigned()) {
      world.seed = seed->get<uint64_t>();
    } else {
      top.Fail("seed must be a non-negative integer, got " + seed->dump(),
               "/seed");
    }
  }
  if (const json* start = top.Get("start_pose", true)) {
    Fields s(*start, "/start_pose", error);
    world.world_from_start.x_m = s.Number("x_m", std::nullopt);
    world.world_from_start.y_m = s.Number("y_m", std::nullopt);
    world.world_from_start.yaw_rad =
        engine::WrapToPi(engine::DegToRad(s.Number("yaw_deg", 0.0)));
    s.Finish();
  }
  ForEachItem(top, "landmarks", true, 1,
              [&](const json& item, const std::string& p, size_t i) {
                ParseGenerator(item, p, i, world, error);
              });
  ForEachItem(top, "obstacles", false, 0,
              [&](const json& item, const std::string& p, size_t) {
                ParseObstacle(item, p, world, error);
              });
  ForEachItem(top, "moving_objects", false, 0,
              [&](const json& item, const std::string& p, size_t i) {
                Fields f(item, p, error);
                Generator g{LandmarkKind::kMoving,
                            f.Number("size_m", 0.05, Rule::kPositive),
                            f.Number("stability_min", 0.8, Rule::kUnit),
                            Random(world.seed, kMovingStream + i), &world};
                ParseMovingObject(f, g);
                f.Finish();
              });
  ForEachItem(top, "teach_paths", true, 1,
              [&](const json& item, const std::string& p, size_t) {
                ParseTeachPath(item, p, world, error);
              });
  top.Finish();
  if (error) return *error;
  const Eigen::Vector2d start(world.world_from_start.x_m,
                              world.world_from_start.y_m);
  for (size_t i = 0; i < world.obstacles.size(); ++i) {
    if (Contains(world.obstacles[i].footprint_m, start)) {
      return InvalidArgument("start_pose (" + FormatNumber(start.x()) + ", " +
                                 FormatNumber(start.y()) +
                                 ") lies inside obstacle " + std::to_string(i),
                             "/start_pose");
    }
  }
  for (const Solid& solid : world.solids) {
    if (solid.bottom_m <= 0.0 && SignedDistance(solid, start) < 0.0) {
      return InvalidArgument(
          "start_pose (" + FormatNumber(start.x()) + ", " +
              FormatNumber(start.y()) + ") lies inside the solid of " +
              (solid.generator >= 0
                   ? "/landmarks/" + std::to_string(solid.generator)
                   : std::string("an obstacle")) +
              " (walls, furniture, trees and facades are solid)",
          "/start_pose");
    }
  }
  return world;
}

Result<World> LoadWorldFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return engine::NotFound("cannot read world file " + path);
  std::ostringstream text;
  text << in.rdbuf();
  Result<World> world = ParseWorld(text.str());
  if (!world) {
    Error e = world.error();
    e.message = path + ": " + e.message;
    return e;
  }
  return world;
}

Result<std::string> FindWorldFile(const std::string& name_or_path,
                                  const std::vector<std::string>& search_dirs) {
  std::string tried = name_or_path;
  std::error_code ec;
  if (std::filesystem::is_regular_file(name_or_path, ec)) return name_or_path;
  for (const std::string& dir : search_dirs) {
    const std::string candidate = dir + "/" + name_or_path + ".json";
    if (std::filesystem::is_regular_file(candidate, ec)) return candidate;
    tried += ", " + candidate;
  }
  return engine::NotFound("world '" + name_or_path + "' not found (tried " +
                          tried + ")");
}

Solid Shifted(const Solid& s, const Eigen::Vector2d& offset_m) {
  Solid moved = s;
  for (Eigen::Vector2d& p : moved.footprint_m) p += offset_m;
  moved.centre_m += offset_m;
  moved.min_m += offset_m;
  moved.max_m += offset_m;
  return moved;
}

double SignedDistance(const Solid& s, const Eigen::Vector2d& point) {
  if (s.radius_m > 0.0) return (point - s.centre_m).norm() - s.radius_m;
  return SignedDistance(s.footprint_m, point);
}

double Clearance(const World& world, const Eigen::Vector2d& point, double t_s,
                 double height_m) {
  double best = std::numeric_limits<double>::infinity();
  for (const Solid& s : world.solids) {
    if (s.bottom_m >= height_m) continue;  // the robot passes beneath
    // The bounding box bounds the distance from below: skip what cannot be
    // nearer than the nearest so far.
    const Eigen::Vector2d outside =
        (s.min_m - point).cwiseMax(point - s.max_m).cwiseMax(0.0);
    if (outside.norm() >= best) continue;
    best = std::min(best, SignedDistance(s, point));
  }
  if (std::isnan(t_s)) return best;
  for (const MovingObject& m : world.moving_objects) {
    best = std::min(best,
                    (point - MovingObjectPosition(m, t_s)).norm() - m.radius_m);
  }
  return best;
}

Obstacle Shifted(const Obstacle& o, const Eigen::Vector2d& offset_m) {
  Obstacle moved = o;
  for (Eigen::Vector2d& p : moved.footprint_m) p += offset_m;
  moved.min_m += offset_m;
  moved.max_m += offset_m;
  return moved;
}

}  // namespace ltnav::drivers::sim
