<library path="lib/libgroundfusion_camera_nodelet">
  <class name="groundfusion_camera/CameraNodelet" type="groundfusion_camera::CameraNodelet"
         base_class_type="nodelet::Nodelet">
    <description>
      RGB-D camera driver (OpenNI2, libfreenect or a synthetic pattern) publishing
      rgb/image_raw (rgb8), depth_registered/image_raw (16UC1, mm), their camera_info
      and the camera TF frames; retries a missing or unplugged device on a timer.
    </description>
  </class>
</library>
