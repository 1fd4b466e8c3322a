"""Run inside Blender (blender -b --factory-startup --python THIS -- EXR OUTDIR W H): loads an
inkpass AOV file as a multilayer image, prints each compositor output of an Image node as
"OUTPUT <name> <type>", and writes the UV output through a Composite node to OUTDIR/UV.exr
(float, no view transform) so the caller can compare its values."""
import sys

import bpy

exr, outdir, width, height = sys.argv[sys.argv.index("--") + 1:][:4]
image = bpy.data.images.load(exr)
scene = bpy.context.scene
# The image's size is not known before its pixels load: the caller gives it.
scene.render.resolution_x, scene.render.resolution_y = int(width), int(height)
scene.render.resolution_percentage = 100
scene.render.engine = 'BLENDER_WORKBENCH'
if scene.camera is None:
    camera = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
    scene.collection.objects.link(camera)
    scene.camera = camera
scene.use_nodes = True
tree = scene.node_tree
for node in list(tree.nodes):
    tree.nodes.remove(node)
source = tree.nodes.new("CompositorNodeImage")
source.image = image
for output in source.outputs:
    print("OUTPUT", output.name, output.type)
composite = tree.nodes.new("CompositorNodeComposite")
tree.links.new(source.outputs["UV"], composite.inputs[0])
settings = scene.render.image_settings
settings.file_format = 'OPEN_EXR'
settings.color_depth = '32'
scene.view_settings.view_transform = 'Standard'
scene.render.filepath = outdir + "/UV.exr"
bpy.ops.render.render(write_still=True)
print("WROTE", scene.render.filepath)
