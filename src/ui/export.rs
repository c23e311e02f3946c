//! PNG export of the current view: the frame's screenshot cropped to the view's rectangle.

/// Encodes RGBA8 pixels (row-major, `size = [w, h]`) as PNG.
pub fn encode_png(rgba: &[u8], size: [u32; 2]) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, size[0], size[1]);
        enc.set_color(png::ColorType::Rgba);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header().map_err(|e| e.to_string())?;
        w.write_image_data(rgba).map_err(|e| e.to_string())?;
    }
    Ok(out)
}

/// Crops a screenshot to `rect` (in points) and encodes it.
pub fn crop_to_png(
    image: &egui::ColorImage,
    rect: egui::Rect,
    pixels_per_point: f32,
) -> Result<Vec<u8>, String> {
    let region = image.region(&rect, Some(pixels_per_point));
    let [w, h] = region.size;
    if w == 0 || h == 0 {
        return Err("the view is empty".into());
    }
    let rgba: Vec<u8> = region.pixels.iter().flat_map(|c| c.to_array()).collect();
    encode_png(&rgba, [w as u32, h as u32])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crop_keeps_the_requested_region() {
        let mut img = egui::ColorImage::filled([40, 30], egui::Color32::WHITE);
        img.pixels[5 * 40 + 10] = egui::Color32::RED;
        let png = crop_to_png(
            &img,
            egui::Rect::from_min_size(egui::pos2(10.0, 5.0), egui::vec2(20.0, 10.0)),
            1.0,
        )
        .unwrap();
        assert_eq!(&png[1..4], b"PNG");
        assert_eq!(u32::from_be_bytes(png[16..20].try_into().unwrap()), 20);
        assert_eq!(u32::from_be_bytes(png[20..24].try_into().unwrap()), 10);
    }
}
