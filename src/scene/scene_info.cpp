#include "dsr/scene_info.hpp"

namespace dsr {

LayerSet gbuffer_layers_needed(const Scene &scene, LayerSet requested) {
  LayerSet layers = requested;
  bool any_uv = false, any_emission = false;
  for (const Instance &inst : scene.instances) {
    const Primitive &prim = scene.primitives[size_t(inst.primitive)];
    any_uv = any_uv || !prim.texcoords[0].empty();
    const Material &m = scene.material_of(prim);
    any_emission = any_emission || m.emits();
  }
  if (!any_uv) layers.erase(Layer::UV);
  if (!any_emission) layers.erase(Layer::Emission);
  return layers;
}

SceneInfo describe_scene(const Scene &scene) {
  SceneInfo info;
  info.triangles = scene.triangle_count();
  info.primitives = scene.primitives.size();
  info.instances = scene.instances.size();
  info.materials = scene.materials.size();
  info.textures = size_t(scene.texture_count);
  info.images = size_t(scene.image_count);
  info.lights = scene.lights.size();
  info.cameras = scene.cameras.size();
  info.scenes = size_t(scene.scene_count);
  info.bounds = scene.bounds;
  info.extensions_used = scene.extensions_used;
  info.extensions_required = scene.extensions_required;
  bool textured = false, blend = false, mask = false;
  for (const Instance &inst : scene.instances) {
    const Material &m = scene.material_of(scene.primitives[size_t(inst.primitive)]);
    textured = textured || m.textured();
    blend = blend || m.alpha_mode == AlphaMode::Blend;
    mask = mask || m.alpha_mode == AlphaMode::Mask;
  }
  info.stages.push_back("geometry");
  if (textured) info.stages.push_back("texturing");
  if (mask) info.stages.push_back("alpha-mask");
  info.stages.push_back(scene.lights.empty() ? "lighting (default light: the scene has none)"
                                             : "lighting (" + std::to_string(scene.lights.size()) + " lights)");
  // With the default --shadows raytraced a light always exists (the scene's or the default one).
  if (scene.triangle_count() > 0) info.stages.push_back("bvh and shadow rays (Embree; --shadows none skips them)");
  if (blend) info.stages.push_back("transparency (forward pass: alpha BLEND surfaces composited in depth order)");
  info.stages.push_back("write");
  info.planes = gbuffer_layers_needed(scene, LayerSet::all());
  return info;
}

} // namespace dsr
