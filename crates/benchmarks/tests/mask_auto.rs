//! `--mask auto` for eval-robotcar: the mask is the image circle of the folder's first image within
//! the camera's valid pixels, said in one line; a file mask is read as before.

use benchmarks::{FisheyeSource, RobotcarData, RobotcarInputs, RobotcarProtocol};
use datasets::mask_source::MaskSource;
use fisheye_camera::FisheyeCamera;

#[test]
fn eval_robotcar_computes_an_auto_mask_from_the_first_image_and_its_camera() {
    let d = tempfile::tempdir().unwrap();
    let images = d.path().join("images");
    std::fs::create_dir(&images).unwrap();
    // lit discs of radius 30 on black; the second frame's would be larger, but the first one counts
    for (name, r) in [("000.png", 30.0), ("001.png", 38.0)] {
        image::GrayImage::from_fn(96, 80, |x, y| {
            let lit = (x as f64 - 48.0).hypot(y as f64 - 40.0) < r;
            image::Luma([if lit { 90 + ((x * 5 + y * 9) % 80) as u8 } else { 1 }])
        })
        .save(images.join(name))
        .unwrap();
    }
    // p(θ) = 40θ − 10θ²: valid within 40 px of the centre, beyond the lit disc
    let cam = FisheyeCamera::new(&[40.0, -10.0], [48.0, 40.0], 1.0, [96, 80]).unwrap();
    let cam_path = d.path().join("cam.json");
    fisheye_camera::io::write_camera_json(&cam_path, &cam, &serde_json::Map::new()).unwrap();
    let inputs = |mask: Option<MaskSource>| RobotcarInputs {
        source: FisheyeSource::Images { images: images.clone(), camera: cam_path.clone() },
        test_bank: None,
        train_bank: None,
        export_pairs: None,
        mask,
        framing: Default::default(),
    };
    let protocol = RobotcarProtocol::default();
    let data = RobotcarData::open(&inputs(Some(MaskSource::Auto)), &protocol).unwrap();
    let first = image::open(images.join("000.png")).unwrap().to_luma8();
    let want = warp_lut::image_circle(&first, Some(&cam), 4).unwrap();
    assert_eq!(data.mask.as_ref(), Some(&want.mask.to_image()));
    assert_eq!(data.mask.as_ref().unwrap().get_pixel(48, 40 - 28)[0], 0, "4 px inside the first disc");
    assert_eq!(data.mask.as_ref().unwrap().get_pixel(48, 40 - 24)[0], 255);
    let note = data.mask_note.expect("auto says how it was made");
    assert!(note.contains("auto, from") && note.contains("000.png"), "{note}");
    // a file of the wrong size is refused as before; none gives no mask and no note
    let small = d.path().join("small.png");
    image::GrayImage::new(10, 10).save(&small).unwrap();
    let e = RobotcarData::open(&inputs(Some(MaskSource::File(small))), &protocol).err().unwrap();
    assert!(format!("{e:#}").contains("a mask is drawn on the camera's full frame"), "{e:#}");
    let none = RobotcarData::open(&inputs(None), &protocol).unwrap();
    assert!(none.mask.is_none() && none.mask_note.is_none());
}
